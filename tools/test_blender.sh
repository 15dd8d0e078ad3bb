#!/usr/bin/env bash
# The real-binary tests: the extension zip in an actual Blender executable.
#
#   bash tools/test_blender.sh                 Debian's Blender 4.3 (trixie) and 5.2 (sid),
#                                              through ../shared/tools/debian-blender
#   BLENDER=/path/to/blender bash tools/test_blender.sh     any Blender binary, run directly
#                                              (GUI tier only if xvfb-run, xdotool, import and
#                                              python3 are on PATH; otherwise it is skipped)
#   SUITES=sid bash tools/test_blender.sh      one Debian suite only
#   KEEP=1 ...                                 keep the work folder (/tmp/ss-blender-tests.*)
#   TIERS="package headless gui" ...           the tiers to run (default all three); without
#                                              package and headless the zip is only installed
#
# The zip is built once (tools/build.sh), then for each Blender, with a temporary
# BLENDER_USER_RESOURCES (the user's own configuration is never touched):
#   (a) package: `--command extension install-file -r user_default -e`, enabled state
#       (--python-expr, then tests/binary/addon_state.py: preferences.addons,
#       addon_utils, registered types, the operator on a cube), disable and re-enable
#       through Preferences (each checked in a fresh process), `--command extension
#       remove`, then gone (and `-c subdivision_shading` unknown again)
#   (b) headless: the README's commands ("Headless and batch") as written, each in its
#       own folder under the work folder, with their exit codes; the error cases with
#       exit codes 2 (bad command line) and 1 (a bad input); the files they wrote are
#       checked by tests/binary/verify_cli.py
#   (c) GUI: tests/binary/gui_driver.sh: Blender with a window under Xvfb, real input
#       with xdotool (sidebar tab, Apply, Ctrl+Z, Ctrl+Shift+Z, F3; the redo panel's
#       Levels and one Ctrl+Z; Live on, Levels by Ctrl+Wheel, Ctrl+Z; Restore; the four
#       sub-panels opened, their labels measured); screenshots in
#       out/blender-tests/<version>/*.png
# Every check prints PASS, FAIL, XFAIL (expected failure, not counted) or XPASS
# (counted as failed); the closing line is "N passed, M failed", and the exit code is
# non-zero on any failure.
set -uo pipefail
cd "$(dirname "$0")/.."
REPO=$(pwd)
DEBIAN_BLENDER=$(cd "$REPO/.." && pwd)/shared/tools/debian-blender
WORK=$(mktemp -d /tmp/ss-blender-tests.XXXXXX)
RESULTS=$WORK/results.tsv
: >"$RESULTS"
T0=$SECONDS

record() {  # record STATUS NAME [DETAIL]
    local status=$1 name=$2 detail=${3:-}
    printf '%s\t%s\t%s\n' "$status" "$name" "$detail" >>"$RESULTS"
    if [[ $status == PASS ]]; then
        printf '%-5s %s\n' "$status" "$name"
    else
        printf '%-5s %s: %s\n' "$status" "$name" "${detail:0:600}"
    fi
}

check() {  # check NAME CONDITION-STATUS(0 = ok) [DETAIL]
    if [[ $2 == 0 ]]; then record PASS "$1"; else record FAIL "$1" "${3:-}"; fi
}

collect() {  # collect LOG FALLBACK-NAME [PHASE]: the RESULT lines a check script printed
    local log=$1 fallback=$2 phase=${3:-} n=0 status name detail
    while IFS=$'\t' read -r _ status name detail; do
        [[ -n $phase ]] && name="${name%% *} $phase ${name#* }"  # after the version
        record "$status" "$name" "$detail"
        n=$((n + 1))
    done < <(grep -a $'^RESULT\t' "$log" || true)
    if ((n == 0)); then record FAIL "$fallback" "no results: see $log"; fi
}

# --- build the zip once -------------------------------------------------------------
if ZIP=$(bash tools/build.sh 2>"$WORK/build.log" | tail -n 1) && [[ -f $ZIP ]]; then
    ZIP=$REPO/$ZIP
    record PASS "build: $(basename "$ZIP")"
else
    record FAIL "build" "tools/build.sh failed: $(tail -n 5 "$WORK/build.log")"
    echo "0 passed, 1 failed"
    exit 1
fi

# --- one Blender ----------------------------------------------------------------------
# blender ARGS...: run the Blender under test in the current folder, with the
# temporary user resources (debian-blender mounts the current folder's parent and
# /tmp at the same paths, so the work folder and the repository both work).
blender() {
    if [[ -n ${BLENDER:-} ]]; then
        BLENDER_USER_RESOURCES=$UR "$BLENDER" "$@"
    else
        BLENDER_USER_RESOURCES=$UR "$DEBIAN_BLENDER" -s "$SUITE" run blender "$@"
    fi
}

step() {  # step NAME DIR ARGS... : run Blender in DIR, log to $LOGS/NAME.log, sets $rc
    local name=$1 dir=$2; shift 2
    LOG=$LOGS/$name.log
    (cd "$dir" && blender "$@") >"$LOG" 2>&1
    rc=$?
}

readme_has() {  # the command is in README.md as written there
    if grep -qF -- "$2" README.md; then record PASS "$1: README.md shows it as run here"
    else record FAIL "$1: README.md shows it as run here" "not found in README.md: $2"; fi
}

test_one() {  # SUITE (empty with BLENDER)
    SUITE=$1
    local t_start=$SECONDS tag
    tag=${SUITE:-custom}
    UR=$WORK/$tag/user
    LOGS=$WORK/$tag/logs
    CLI=$WORK/$tag/cli
    mkdir -p "$UR" "$LOGS" "$CLI"
    step version "$REPO" --version
    V=$(grep -a -m1 -o 'Blender [0-9][0-9.]*' "$LOG" | cut -d' ' -f2)
    if [[ $rc != 0 || -z $V ]]; then
        record FAIL "$tag: blender --version" "exit $rc: $(tail -n 3 "$LOG")"
        return
    fi
    echo "=== Blender $V ($tag) ==="

    local t_headless=0
    if [[ " $TIERS " == *" package "* ]]; then
    # (a) install, enabled, disable, enable, remove, gone ---------------------------
    step a1-install "$REPO" --command extension install-file -r user_default -e "$ZIP"
    check "$V install-file -r user_default -e: exit 0" "$rc" "exit $rc: $(tail -n 3 "$LOG")"
    grep -q 'Installed "subdivision_shading"' "$LOG"
    check "$V install-file: 'Installed \"subdivision_shading\"'" $? "$(tail -n 3 "$LOG")"
    step a2-enabled-expr "$REPO" -b --python-expr "
import addon_utils, bpy
m = 'bl_ext.user_default.subdivision_shading'
print('ENABLED', m in bpy.context.preferences.addons, addon_utils.check(m))
"
    grep -q '^ENABLED True (True, True)' "$LOG"
    check "$V --python-expr: enabled in preferences.addons and addon_utils.check" $? \
        "$(grep -a '^ENABLED' "$LOG" || tail -n 3 "$LOG")"
    step a3-enabled "$REPO" -b --python tests/binary/addon_state.py -- enabled disable
    collect "$LOG" "$V addon_state enabled" "(installed)"
    step a4-disabled "$REPO" -b --python tests/binary/addon_state.py -- disabled enable
    collect "$LOG" "$V addon_state disabled" "(disabled)"
    step a5-reenabled "$REPO" -b --python tests/binary/addon_state.py -- enabled
    collect "$LOG" "$V addon_state re-enabled" "(re-enabled)"
    step a6-remove "$REPO" --command extension remove user_default.subdivision_shading
    check "$V extension remove user_default.subdivision_shading: exit 0" "$rc" "$(tail -n 3 "$LOG")"
    step a7-absent "$REPO" -b --python tests/binary/addon_state.py -- absent
    collect "$LOG" "$V addon_state absent" "(removed)"
    step a8-command-gone "$REPO" -b -c subdivision_shading --help
    [[ $rc != 0 ]] && grep -q 'Unrecognized command' "$LOG"
    check "$V after remove: -c subdivision_shading is an unknown command" $? "exit $rc: $(tail -n 2 "$LOG")"
    fi

    if [[ " $TIERS " == *" headless "* ]]; then

    # (b) headless: install again, then the README's commands ------------------------
    step b0-reinstall "$REPO" --command extension install-file -r user_default -e "$ZIP"
    check "$V install again after remove: exit 0" "$rc" "$(tail -n 3 "$LOG")"
    step b0-state "$REPO" -b --python tests/binary/addon_state.py -- enabled gui-prefs
    collect "$LOG" "$V addon_state after reinstall" "(reinstalled)"
    step b0-inputs "$REPO" -b --factory-startup --python tests/binary/make_inputs.py -- "$CLI"
    check "$V make the inputs (scene.blend, scans/cube.ply)" "$rc" "$(tail -n 3 "$LOG")"
    local d
    for d in ex_obj ex_glb/meshes ex_save ex_shaded ex_batch/meshes/sub ex_batch/scans \
             ex_pyexpr/meshes/sub ex_loop/meshes ex_recipe ex_error/usage_out; do
        mkdir -p "$CLI/$d"
    done
    cp tests/data/spot_control_mesh.obj "$CLI/ex_obj/spot.obj"
    cp tests/data/spot_control_mesh.obj "$CLI/ex_glb/meshes/spot.obj"
    cp tests/data/catmark_fvar_bound1.obj "$CLI/ex_glb/meshes/catmark.obj"
    cp "$CLI/scene_save.blend" "$CLI/ex_save/scene.blend"
    cp "$CLI/scene.blend" "$CLI/ex_shaded/scene.blend"
    cp "$CLI/scene.blend" "$CLI/ex_recipe/scene.blend"
    cp tests/data/spot_control_mesh.obj "$CLI/ex_batch/meshes/spot.obj"
    cp tests/data/catmark_fvar_bound1.obj "$CLI/ex_batch/meshes/sub/catmark.obj"
    cp "$CLI/scans/cube.ply" "$CLI/ex_batch/scans/cube.ply"
    cp tests/data/spot_control_mesh.obj "$CLI/ex_pyexpr/meshes/spot.obj"
    cp tests/data/catmark_fvar_bound1.obj "$CLI/ex_pyexpr/meshes/sub/catmark.obj"
    cp tests/data/spot_control_mesh.obj "$CLI/ex_loop/meshes/spot.obj"
    cp tests/data/catmark_fvar_bound1.obj "$CLI/ex_loop/meshes/catmark.obj"
    cp tests/data/spot_control_mesh.obj "$CLI/ex_error/spot.obj"
    printf 'this is not\nan OBJ file\nv 1 2\n' >"$CLI/ex_error/broken.obj"

    local cmd
    cmd="blender -b -c subdivision_shading --help"
    readme_has "$V help" "$cmd"
    step b1-help "$CLI" -b -c subdivision_shading --help
    [[ $rc == 0 ]] && grep -q -- '--normal-level' "$LOG" && grep -q -- '--scheme' "$LOG"
    check "$V $cmd: exit 0, lists --scheme and --normal-level" $? "exit $rc: $(tail -n 3 "$LOG")"

    cmd="blender -b -c subdivision_shading --levels 2 -o out/spot.obj spot.obj"
    readme_has "$V obj" "$cmd"
    step b2-obj "$CLI/ex_obj" -b -c subdivision_shading --levels 2 -o out/spot.obj spot.obj
    check "$V $cmd: exit 0" "$rc" "$(tail -n 3 "$LOG")"
    grep -Eq 'subdivision_shading: .*spot\.obj: 1 object, 180 -> [0-9]+ faces, .* -> out/spot\.obj' "$LOG"
    check "$V obj example: summary line '1 object, 180 -> N faces ... -> out/spot.obj'" $? \
        "$(grep -a 'subdivision_shading:' "$LOG" | tail -n 2)"

    cmd="blender -b -c subdivision_shading --scheme LOOP --normal-level 1 --format glb -o out/ 'meshes/*.obj'"
    readme_has "$V glb" "$cmd"
    step b3-glb "$CLI/ex_glb" -b -c subdivision_shading --scheme LOOP --normal-level 1 --format glb -o out/ 'meshes/*.obj'
    check "$V $cmd: exit 0" "$rc" "$(tail -n 3 "$LOG")"
    grep -q '2 of 2 inputs written' "$LOG"
    check "$V glb example: '2 of 2 inputs written'" $? "$(grep -a 'subdivision_shading:' "$LOG" | tail -n 2)"

    cmd="blender -b scene.blend -c subdivision_shading --objects Body,Head --save"
    readme_has "$V --save" "$cmd"
    step b4-save "$CLI/ex_save" -b scene.blend -c subdivision_shading --objects Body,Head --save
    check "$V $cmd: exit 0" "$rc" "$(tail -n 3 "$LOG")"

    cmd="blender -b -c subdivision_shading --blend-factor -0.5 -o shaded.blend scene.blend"
    readme_has "$V .blend" "$cmd"
    step b5-shaded "$CLI/ex_shaded" -b -c subdivision_shading --blend-factor -0.5 -o shaded.blend scene.blend
    check "$V $cmd: exit 0" "$rc" "$(tail -n 3 "$LOG")"

    cmd="blender -b -c subdivision_shading --levels 2 --normal-level 1 -o out/ 'meshes/**/*.obj' 'scans/*.ply'"
    readme_has "$V batch" "$cmd"
    step b6-batch "$CLI/ex_batch" -b -c subdivision_shading --levels 2 --normal-level 1 -o out/ 'meshes/**/*.obj' 'scans/*.ply'
    check "$V $cmd: exit 0" "$rc" "$(tail -n 3 "$LOG")"
    grep -q '3 of 3 inputs written' "$LOG"
    check "$V batch recipe: '3 of 3 inputs written'" $? "$(grep -a 'subdivision_shading:' "$LOG" | tail -n 2)"

    # the --python-expr recipe, as in the README
    local expr="
import pathlib, sys
from bl_ext.user_default.subdivision_shading import cli
files = sorted(str(p) for p in pathlib.Path('meshes').rglob('*.obj'))
sys.exit(cli.execute(['--scheme', 'LOOP', '-o', 'out/', *files]))
"
    readme_has "$V --python-expr recipe" "sys.exit(cli.execute(['--scheme', 'LOOP', '-o', 'out/', *files]))"
    step b7-pyexpr "$CLI/ex_pyexpr" -b --python-expr "$expr"
    check "$V --python-expr recipe (cli.execute): exit 0" "$rc" "$(tail -n 3 "$LOG")"

    # one process per file, as in the README
    readme_has "$V per-file loop" 'blender -b -c subdivision_shading -q -o out/ "$f" || echo "failed: $f"'
    local f loop_ok=0 loop_out=""
    for f in "$CLI"/ex_loop/meshes/*.obj; do
        f=meshes/$(basename "$f")
        step "b8-loop-$(basename "$f")" "$CLI/ex_loop" -b -c subdivision_shading -q -o out/ "$f" || true
        if [[ $rc != 0 ]]; then loop_ok=1; loop_out+="failed: $f; "; fi
        if grep -aq '^subdivision_shading:' "$LOG"; then loop_ok=1; loop_out+="-q printed: $(grep -a '^subdivision_shading:' "$LOG" | head -n 1); "; fi
    done
    check "$V per-file loop (-q): every file exit 0, nothing printed by -q" "$loop_ok" "$loop_out"

    # the operator from a script (README: "The operator from a script")
    local recipe="
import bpy, sys
meshes = [ob for ob in bpy.context.scene.objects if ob.type == 'MESH']
for ob in bpy.context.scene.objects:
    ob.select_set(ob in meshes)
bpy.context.view_layer.objects.active = meshes[0]
try:
    bpy.ops.object.subdivision_shading(scheme='CATMULL_CLARK', levels=2, normal_level=1)
except RuntimeError as error:  # an ERROR report: nothing was changed
    print('subdivision shading failed:', error, file=sys.stderr)
    sys.exit(1)
bpy.ops.wm.save_as_mainfile(filepath=bpy.data.filepath.replace('.blend', '_shaded.blend'), copy=True)
"
    readme_has "$V operator recipe" "bpy.ops.object.subdivision_shading(scheme='CATMULL_CLARK', levels=2, normal_level=1)"
    step b9-recipe "$CLI/ex_recipe" -b scene.blend --python-expr "$recipe"
    check "$V operator recipe (blender -b scene.blend --python-expr ...): exit 0" "$rc" "$(tail -n 3 "$LOG")"

    # error cases: exit code 2 (bad command line, nothing done) and 1 (a bad input)
    step e1-combination "$CLI/ex_error" -b -c subdivision_shading --normal-level 3 --levels 2 -o usage_out/spot.obj spot.obj
    [[ $rc == 2 && $(grep -ac 'error:' "$LOG") == 1 ]]
    check "$V --normal-level 3 --levels 2: exit 2 with one error: line" $? \
        "exit $rc: $(grep -a 'error' "$LOG" | head -n 3)"
    step e2-nothing "$CLI/ex_error" -b -c subdivision_shading spot.obj
    [[ $rc == 2 ]] && grep -q 'nothing to write: give -o/--output or --save' "$LOG"
    check "$V no -o / --save: exit 2, 'nothing to write: give -o/--output or --save'" $? \
        "exit $rc: $(grep -a 'error' "$LOG" | head -n 3)"
    step e3-unknown "$CLI/ex_error" -b -c subdivision_shading --no-such-option -o usage_out/ spot.obj
    [[ $rc == 2 && $(grep -ac 'error:' "$LOG") == 1 ]]
    check "$V unknown option: exit 2 with one error: line" $? "exit $rc: $(grep -a 'error' "$LOG" | head -n 3)"
    step e4-bad-input "$CLI/ex_error" -b -c subdivision_shading -o out/ spot.obj broken.obj
    [[ $rc == 1 ]] && grep -q '\[2/2\] broken.obj: error:' "$LOG" \
        && grep -q '1 of 2 inputs written, 1 failed: broken.obj' "$LOG"
    check "$V a broken input among good ones: exit 1, its error line, the others written" $? \
        "exit $rc: $(grep -a 'subdivision_shading:' "$LOG" | tail -n 3)"

    step b10-verify "$REPO" -b --python tests/binary/verify_cli.py -- "$CLI"
    collect "$LOG" "$V verify_cli.py"
    t_headless=$((SECONDS - t_start))
    fi

    [[ " $TIERS " == *" gui "* ]] || return 0
    if [[ " $TIERS " != *" headless "* ]]; then  # the GUI tier needs it installed
        step g0-install "$REPO" --command extension install-file -r user_default -e "$ZIP"
        check "$V install-file for the GUI tier: exit 0" "$rc" "exit $rc: $(tail -n 3 "$LOG")"
        step g0-state "$REPO" -b --python tests/binary/addon_state.py -- enabled gui-prefs
        collect "$LOG" "$V addon_state before the GUI tier" "(installed)"
    fi
    # (c) GUI ------------------------------------------------------------------------
    local shots=$REPO/out/blender-tests/$V run=$WORK/$tag/gui t_gui=$SECONDS
    mkdir -p "$shots" "$run"
    if [[ -n ${BLENDER:-} ]]; then
        if command -v xvfb-run >/dev/null && command -v xdotool >/dev/null \
                && command -v import >/dev/null && command -v python3 >/dev/null; then
            BLENDER_USER_RESOURCES=$UR xvfb-run -a -s "-screen 0 1400x900x24" \
                bash tests/binary/gui_driver.sh "$BLENDER" "$run" "$shots" >"$LOGS/gui.log" 2>&1
            collect "$LOGS/gui.log" "$V GUI tier"
        else
            record SKIP "$V GUI tier" "needs xvfb-run, xdotool, import (ImageMagick) and python3 on PATH"
        fi
    else
        BLENDER_USER_RESOURCES=$UR "$DEBIAN_BLENDER" -s "$SUITE" gui \
            bash tests/binary/gui_driver.sh blender "$run" "$shots" >"$LOGS/gui.log" 2>&1
        collect "$LOGS/gui.log" "$V GUI tier"
    fi
    cp "$run/blender.log" "$shots/blender-console.log" 2>/dev/null
    local where=""
    compgen -G "$shots/*.png" >/dev/null && where="; screenshots in out/blender-tests/$V/"
    TIMINGS+=("Blender $V: $((SECONDS - t_start)) s (install + headless $t_headless s, GUI $((SECONDS - t_gui)) s)$where")
}

TIMINGS=()
TIERS=${TIERS:-package headless gui}
if [[ -n ${BLENDER:-} ]]; then
    test_one ""
else
    for suite in ${SUITES:-trixie sid}; do
        test_one "$suite"
    done
fi

# --- summary --------------------------------------------------------------------------
echo
echo "=== summary ($((SECONDS - T0)) s) ==="
for t in "${TIMINGS[@]}"; do echo "$t"; done
passed=$(grep -c $'^PASS\t' "$RESULTS")
failed=$(grep -Ec $'^(FAIL|XPASS)\t' "$RESULTS")
xfailed=$(grep -c $'^XFAIL\t' "$RESULTS")
skipped=$(grep -c $'^SKIP\t' "$RESULTS")
grep -E $'^(FAIL|XPASS|XFAIL|SKIP)\t' "$RESULTS" | while IFS=$'\t' read -r status name detail; do
    printf '%-5s %s\n' "$status" "$name"
done
((xfailed)) && echo "$xfailed xfail (expected failures, not counted as failed)"
((skipped)) && echo "$skipped skipped"
if ((failed)) || [[ -n ${KEEP:-} ]]; then
    echo "work folder kept: $WORK"
else
    rm -rf "$WORK"
fi
echo "$passed passed, $failed failed"
((failed == 0))
