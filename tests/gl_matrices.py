"""The OpenGL perspective matrix, written for the tests independently of renderer.camera."""
import math

import numpy as np


def perspective(yfov=math.radians(90), aspect=1.0, znear=0.1, zfar=100.0):
    """(4, 4) float64 OpenGL projection: yfov in radians, aspect = width / height."""
    f = 1.0 / math.tan(yfov / 2.0)
    p = np.zeros((4, 4))
    p[0, 0] = f / aspect
    p[1, 1] = f
    p[2, 2] = (zfar + znear) / (znear - zfar)
    p[2, 3] = 2.0 * zfar * znear / (znear - zfar)
    p[3, 2] = -1.0
    return p
