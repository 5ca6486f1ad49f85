"""Whether the compiled (numba) kernels run: ``REACTIVE_STEPPING_JIT=0`` turns them all off.

Off, every module runs its plain Python / NumPy implementation of the same computation (the
reference the kernels are tested against). Each module keeps its own ``_USE_KERNELS`` copy of
:data:`ENABLED`, so that a test can switch one module to its reference path.
"""

from __future__ import annotations

import os

#: Read once, at import.
ENABLED: bool = os.environ.get("REACTIVE_STEPPING_JIT", "1") != "0"
