import os
import sys

# The model's matrices are 6x6: BLAS threads only spin. Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

try:  # Ctrl-C at any point, even while importing, is one line and 130
    from .cli import main  # noqa: E402

    code = main()
except KeyboardInterrupt:  # outside run_main: while importing or parsing
    print("interrupted", file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(130)  # not sys.exit: an interrupt caught inside an import makes CPython re-raise SIGINT at exit
sys.exit(code)
