import os
import sys

# The model's matrices are 6x6: BLAS threads only spin. Set before numpy loads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from .apps.cli import main  # noqa: E402

sys.exit(main())
