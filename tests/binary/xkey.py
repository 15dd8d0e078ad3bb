"""Press and release keys through the X server's XTEST extension (real X input).

    python3 tests/binary/xkey.py KEYSYM [KEYSYM ...]      e.g. F3

Used by gui_driver.sh for the function keys only: xdotool 3.20160805 (Debian's,
in trixie and sid) sends F1..F12 with Alt held down under sid's keyboard map
(Blender 5.2 then sees Alt+F3, which is not the menu search).  This sends the
keycode the server maps to the keysym, with no modifier.  Needs libX11 and
libXtst (xdotool depends on both).
"""

import ctypes
import sys

x11 = ctypes.CDLL("libX11.so.6")
xtst = ctypes.CDLL("libXtst.so.6")
x11.XOpenDisplay.restype = ctypes.c_void_p
x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
x11.XStringToKeysym.restype = ctypes.c_ulong
x11.XStringToKeysym.argtypes = [ctypes.c_char_p]
x11.XKeysymToKeycode.restype = ctypes.c_ubyte
x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
x11.XFlush.argtypes = [ctypes.c_void_p]
x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
xtst.XTestFakeKeyEvent.argtypes = [ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_ulong]

display = x11.XOpenDisplay(None)
if not display:
    sys.exit("xkey: cannot open the X display")
for name in sys.argv[1:]:
    keycode = x11.XKeysymToKeycode(display, x11.XStringToKeysym(name.encode()))
    if not keycode:
        sys.exit(f"xkey: no keycode for {name!r}")
    xtst.XTestFakeKeyEvent(display, keycode, 1, 0)
    xtst.XTestFakeKeyEvent(display, keycode, 0, 0)
x11.XFlush(display)
x11.XCloseDisplay(display)
