"""The numpy array types of armdyn's annotations."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
"""A float64 array of any shape: states, parameters, matrices."""
IndexArray = NDArray[np.int_]
"""An integer array of indices (coordinates, columns, lines)."""
