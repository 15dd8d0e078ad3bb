#!/usr/bin/env bash
# The GUI tier's driver: Blender with a window under an X server (Xvfb), real
# input with xdotool, screenshots with ImageMagick's `import`.
#
#   bash tests/binary/gui_driver.sh BLENDER RUNDIR SHOTDIR
#
# Run it where DISPLAY is an X server of 1400x900 (or W x H from GUI_SIZE=WxH)
# with xdotool and import on PATH, e.g. inside `debian-blender gui` (that is
# what tools/test_blender.sh does), with BLENDER_USER_RESOURCES pointing at a
# temporary folder where the extension is installed and enabled.
#
# Blender runs tests/binary/gui_steps.py as its start-up script (`--python`).
# That script writes requests RUNDIR/req-NNN.txt, one action a line:
#   move X Y | click BUTTON | key KEYS | keydown KEY | keyup KEY | type TEXT | sync |
#   sleep SECONDS | shot NAME
# This driver performs each request in order (sync = the key Ctrl+Alt+Shift+K,
# bound by the script to an operator that records what Blender saw), then
# touches RUNDIR/ack-NNN.  When the script is done it quits Blender; the driver
# then runs tests/binary/check_gui.py on the reports, which prints
# RESULT<TAB>STATUS<TAB>NAME<TAB>DETAIL lines; the exit code is its exit code.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BLENDER=$1 RUN=$2 SHOTS=$3
size=${GUI_SIZE:-1400x900}
mkdir -p "$RUN" "$SHOTS"
rm -f "$RUN"/req-* "$RUN"/ack-* "$RUN"/report-*.json "$RUN"/finished "$SHOTS"/*.png

"$BLENDER" -p 0 0 "${size%x*}" "${size#*x}" --python "$here/gui_steps.py" -- "$RUN" \
    >"$RUN/blender.log" 2>&1 &
pid=$!
start=$SECONDS
deadline=$((SECONDS + ${GUI_TIMEOUT:-240}))
seq=1
while :; do
    req=$(printf '%s/req-%03d.txt' "$RUN" "$seq")
    if [[ -f $req ]]; then
        while IFS= read -r line; do
            read -r verb a b <<<"$line"
            case $verb in
                move) xdotool mousemove "$a" "$b" ;;
                click) xdotool click "$a" ;;
                key)
                    # function keys through XTEST directly: see xkey.py
                    if [[ $a =~ ^F[0-9]+$ ]]; then python3 "$here/xkey.py" "$a"; else xdotool key "$a"; fi ;;
                keydown) xdotool keydown "$a" ;;
                keyup) xdotool keyup "$a" ;;
                type) xdotool type --delay 60 "${line#type }" ;;
                sync) xdotool key ctrl+alt+shift+k ;;
                sleep) sleep "$a" ;;
                shot) import -window root "$SHOTS/$a.png" ;;
                *) echo "gui_driver: unknown action: $line" >&2 ;;
            esac
        done <"$req"
        touch "$(printf '%s/ack-%03d' "$RUN" "$seq")"
        seq=$((seq + 1))
        continue
    fi
    if [[ -f $RUN/finished ]] || ! kill -0 "$pid" 2>/dev/null; then break; fi
    if ((SECONDS > deadline)); then
        echo "gui_driver: timed out after $((SECONDS - start)) s waiting for request $seq" >&2
        break
    fi
    sleep 0.05
done
# Blender quits itself when the steps are done; give it a moment, then stop it.
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
if kill -0 "$pid" 2>/dev/null; then
    echo "gui_driver: Blender did not quit, killing it" >&2
    kill "$pid"; sleep 1; kill -9 "$pid" 2>/dev/null
fi
wait "$pid"
echo $? >"$RUN/blender.rc"
echo "gui_driver: $((SECONDS - start)) s, $((seq - 1)) requests, Blender exit code $(cat "$RUN/blender.rc")" >&2
python3 "$here/check_gui.py" "$RUN"
