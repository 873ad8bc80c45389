import gc
import sys

from .cli import main

status = main()
# Frozen, the objects numba, LLVM and matplotlib made are skipped by the interpreter's last
# garbage collections at exit, which otherwise walk them all: 0.12-0.23 s of a later `evkat
# tonight`, 30 ms with this. Everything is still torn down (modules, atexit handlers, files).
gc.freeze()
sys.exit(status)
