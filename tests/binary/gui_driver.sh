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
# bound by the script to an operator that records what Blender saw; after each
# move it waits until Blender has handled it, see below), then touches
# RUNDIR/ack-NNN.  Screenshots are taken raw (PPM) and made PNG after Blender quit.  When the script is done it quits Blender; the driver
# then runs tests/binary/check_gui.py on the reports, which prints
# RESULT<TAB>STATUS<TAB>NAME<TAB>DETAIL lines; the exit code is its exit code.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
BLENDER=$1 RUN=$2 SHOTS=$3
size=${GUI_SIZE:-1400x900}
mkdir -p "$RUN" "$SHOTS"
rm -f "$RUN"/req-* "$RUN"/ack-* "$RUN"/report-*.json "$RUN"/finished "$RUN"/moved \
    "$SHOTS"/*.png "$SHOTS"/*.ppm

"$BLENDER" -p 0 0 "${size%x*}" "${size#*x}" --python "$here/gui_steps.py" -- "$RUN" \
    >"$RUN/blender.log" 2>&1 &
pid=$!
start=$SECONDS
wait_moved() {  # until Blender has counted a move past $1 (3 s at most)
    local n=$1 t=0
    while ((t < 300)); do
        read -r n <"$RUN/moved" 2>/dev/null || n=0
        ((n > $1)) && return 0
        sleep 0.01; t=$((t + 1))
    done
    echo "gui_driver: move to $a $b not seen by Blender within 3 s" >&2
}
deadline=$((SECONDS + ${GUI_TIMEOUT:-240}))
seq=1
while :; do
    req=$(printf '%s/req-%03d.txt' "$RUN" "$seq")
    if [[ -f $req ]]; then
        # consecutive key and button actions go to one xdotool process (its command
        # chaining: same events, same order, without a process start per event).
        # A pointer move is followed by Ctrl+Alt+Shift+J and a wait until Blender has
        # handled it (gui_steps.py counts it in RUN/moved): Blender activates the
        # button under the pointer only on a mouse-move event it adds itself after
        # handling the move, so a key or click sent before that would still go to the
        # button the pointer left.  Sent after, it is queued behind that event.
        chain=()
        while IFS= read -r line; do
            read -r verb a b <<<"$line"
            case $verb in
                click) chain+=(click "$a"); continue ;;
                key) if [[ ! $a =~ ^F[0-9]+$ ]]; then chain+=(key --delay 1 "$a"); continue; fi ;;
                keydown) chain+=(keydown "$a"); continue ;;
                keyup) chain+=(keyup "$a"); continue ;;
                sync) chain+=(key --delay 1 ctrl+alt+shift+k); continue ;;
            esac
            if ((${#chain[@]})); then xdotool "${chain[@]}"; chain=(); fi
            case $verb in
                move) read -r moved <"$RUN/moved" || moved=0
                      xdotool mousemove "$a" "$b" key --delay 1 ctrl+alt+shift+j
                      wait_moved "$moved" ;;
                # function keys through XTEST directly: see xkey.py
                key) python3 "$here/xkey.py" "$a" ;;
                type) xdotool type --delay 60 "${line#type }" ;;
                sleep) sleep "$a" ;;
                # raw now (quick, while Blender runs), PNG after Blender quit
                shot) import -window root "$SHOTS/$a.ppm" ;;
                *) echo "gui_driver: unknown action: $line" >&2 ;;
            esac
        done <"$req"
        if ((${#chain[@]})); then xdotool "${chain[@]}"; fi
        touch "$(printf '%s/ack-%03d' "$RUN" "$seq")"
        seq=$((seq + 1))
        continue
    fi
    if [[ -f $RUN/finished ]] || ! kill -0 "$pid" 2>/dev/null; then break; fi
    if ((SECONDS > deadline)); then
        echo "gui_driver: timed out after $((SECONDS - start)) s waiting for request $seq" >&2
        break
    fi
    sleep 0.02
done
# Blender quits itself when the steps are done; give it a moment, then stop it.
for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
if kill -0 "$pid" 2>/dev/null; then
    echo "gui_driver: Blender did not quit, killing it" >&2
    kill "$pid"; sleep 1; kill -9 "$pid" 2>/dev/null
fi
wait "$pid"
echo $? >"$RUN/blender.rc"
find "$SHOTS" -maxdepth 1 -name '*.ppm' -print0 \
    | xargs -0 -r -P 4 -I{} sh -c 'convert "$1" "${1%.ppm}.png" && rm -f "$1"' _ {}
echo "gui_driver: $((SECONDS - start)) s, $((seq - 1)) requests, Blender exit code $(cat "$RUN/blender.rc")" >&2
python3 "$here/check_gui.py" "$RUN"
