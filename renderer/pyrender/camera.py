"""pyrender's cameras (`PerspectiveCamera`, `OrthographicCamera`, `IntrinsicsCamera`) with its
checks, defaults and projection matrices, and `MatrixCamera`, the renderer camera that draws
through such a matrix exactly.

The matrices are pyrender 0.1.45's, for the viewport being rendered:
- perspective: x_ndc = x / (a t d), y_ndc = y / (t d) with t = tan(yfov / 2), d = -z_eye and a
  the camera's aspectRatio, or the viewport's width / height when it has none;
- orthographic: pyrender draws with xmag = ymag width / height (its xmag is not used when a
  viewport is known), ymag as given;
- intrinsics: P00 = 2 fx / W, P11 = 2 fy / H, P02 = 1 - 2 cx / W, P12 = 2 cy / H - 1, so a point
  lands at x_s = fx X / Z + cx, y_s = fy Y / Z + cy (OpenCV's frame) in screen coordinates
  whose pixel centres are at i + 0.5: pyrender's (cx, cy) are OpenCV's plus half a pixel.
  `renderer.Camera.from_intrinsics` stays OpenCV-exact; this one keeps pyrender's images.
"""
from __future__ import annotations

import math

import numpy as np

from ..camera import Camera as _RendererCamera
from .constants import DEFAULT_Z_FAR, DEFAULT_Z_NEAR


class Camera:
    """The base of pyrender's cameras: znear (>= 0), zfar (> znear), name."""

    def __init__(self, znear=DEFAULT_Z_NEAR, zfar=DEFAULT_Z_FAR, name=None):
        self.name = name
        self.znear = znear
        self.zfar = zfar

    @property
    def name(self):
        return self._name

    @name.setter
    def name(self, value):
        self._name = None if value is None else str(value)

    @property
    def znear(self) -> float:
        return self._znear

    @znear.setter
    def znear(self, value):
        value = float(value)
        if value < 0:
            raise ValueError("z-near must be >= 0.0")
        self._znear = value

    @property
    def zfar(self):
        return self._zfar

    @zfar.setter
    def zfar(self, value):
        value = float(value)
        if value <= 0 or value <= self.znear:
            raise ValueError("zfar must be >0 and >znear")
        self._zfar = value

    def get_projection_matrix(self, width=None, height=None) -> np.ndarray:
        raise NotImplementedError


def _depth_rows(p: np.ndarray, n: float, f) -> None:
    """OpenGL's perspective z row (its infinite-far form when f is None) and w = -z_eye."""
    p[3, 2] = -1.0
    if f is None:
        p[2, 2], p[2, 3] = -1.0, -2.0 * n
    else:
        p[2, 2], p[2, 3] = (f + n) / (n - f), 2.0 * f * n / (n - f)


class PerspectiveCamera(Camera):
    """yfov (radians, > 0; required), znear (default 0.05), zfar (default None: an infinite far
    plane), aspectRatio (None: the viewport's width / height)."""

    def __init__(self, yfov, znear=DEFAULT_Z_NEAR, zfar=None, aspectRatio=None, name=None):
        super().__init__(znear=znear, zfar=zfar, name=name)
        self.yfov = yfov
        self.aspectRatio = aspectRatio

    @property
    def yfov(self) -> float:
        return self._yfov

    @yfov.setter
    def yfov(self, value):
        value = float(value)
        if value <= 0.0:
            raise ValueError("Field of view must be positive")
        self._yfov = value

    @property
    def zfar(self):
        return self._zfar

    @zfar.setter
    def zfar(self, value):
        if value is not None:
            value = float(value)
            if value <= 0 or value <= self.znear:
                raise ValueError("zfar must be >0 and >znear")
        self._zfar = value

    @property
    def aspectRatio(self):
        return self._aspectRatio

    @aspectRatio.setter
    def aspectRatio(self, value):
        if value is not None:
            value = float(value)
            if value <= 0.0:
                raise ValueError("Aspect ratio must be positive")
        self._aspectRatio = value

    def get_projection_matrix(self, width=None, height=None) -> np.ndarray:
        """(4, 4) float64 OpenGL perspective matrix; width and height (pixels) give the aspect
        ratio when the camera has none (ValueError when neither does)."""
        a = self.aspectRatio
        if a is None:
            if width is None or height is None:
                raise ValueError("Aspect ratio of camera must be defined")
            a = float(width) / float(height)
        t = math.tan(self.yfov / 2.0)
        p = np.zeros((4, 4))
        p[0, 0] = 1.0 / (a * t)
        p[1, 1] = 1.0 / t
        _depth_rows(p, self.znear, self.zfar)
        return p


class OrthographicCamera(Camera):
    """xmag, ymag (> 0; half the view's width and height), znear (> 0, default 0.05), zfar
    (default 100)."""

    def __init__(self, xmag, ymag, znear=DEFAULT_Z_NEAR, zfar=DEFAULT_Z_FAR, name=None):
        super().__init__(znear=znear, zfar=zfar, name=name)
        self.xmag = xmag
        self.ymag = ymag

    def _mag(name):
        def get(self):
            return getattr(self, "_" + name)

        def set_(self, value):
            value = float(value)
            if value <= 0.0:
                raise ValueError(f"{name[0].upper()} magnification must be positive")
            setattr(self, "_" + name, value)
        return property(get, set_)

    xmag = _mag("xmag")
    ymag = _mag("ymag")
    del _mag

    @property
    def znear(self) -> float:
        return self._znear

    @znear.setter
    def znear(self, value):
        value = float(value)
        if value <= 0:
            raise ValueError("z-near must be > 0.0")
        self._znear = value

    def get_projection_matrix(self, width=None, height=None) -> np.ndarray:
        """(4, 4) float64 orthographic matrix; with a viewport size, xmag is replaced by
        ymag width / height (square pixels), as pyrender draws."""
        xmag, ymag = self.xmag, self.ymag
        if width is not None and height is not None:
            xmag = width / height * ymag
        n, f = self.znear, self.zfar
        p = np.zeros((4, 4))
        p[0, 0] = 1.0 / xmag
        p[1, 1] = 1.0 / ymag
        p[2, 2] = 2.0 / (n - f)
        p[2, 3] = (f + n) / (n - f)
        p[3, 3] = 1.0
        return p


class IntrinsicsCamera(Camera):
    """fx, fy, cx, cy in pixels of the viewport being rendered (pyrender's principal point:
    see the module docstring), znear (default 0.05), zfar (default 100, None for infinite)."""

    def __init__(self, fx, fy, cx, cy, znear=DEFAULT_Z_NEAR, zfar=DEFAULT_Z_FAR, name=None):
        super().__init__(znear=znear, zfar=zfar, name=name)
        self.fx, self.fy, self.cx, self.cy = fx, fy, cx, cy

    fx = property(lambda self: self._fx, lambda self, v: setattr(self, "_fx", float(v)))
    fy = property(lambda self: self._fy, lambda self, v: setattr(self, "_fy", float(v)))
    cx = property(lambda self: self._cx, lambda self, v: setattr(self, "_cx", float(v)))
    cy = property(lambda self: self._cy, lambda self, v: setattr(self, "_cy", float(v)))

    @property
    def zfar(self):
        return self._zfar

    @zfar.setter
    def zfar(self, value):
        # pyrender's IntrinsicsCamera draws an infinite far plane when zfar is None.
        if value is not None:
            value = float(value)
            if value <= 0 or value <= self.znear:
                raise ValueError("zfar must be >0 and >znear")
        self._zfar = value

    def get_projection_matrix(self, width, height) -> np.ndarray:
        """(4, 4) float64, pyrender's off-centre frustum for a width x height viewport."""
        width, height = float(width), float(height)
        p = np.zeros((4, 4))
        p[0, 0] = 2.0 * self.fx / width
        p[1, 1] = 2.0 * self.fy / height
        p[0, 2] = 1.0 - 2.0 * self.cx / width
        p[1, 2] = 2.0 * self.cy / height - 1.0
        _depth_rows(p, self.znear, self.zfar)
        return p


class MatrixCamera(_RendererCamera):
    """A `renderer.Camera` that projects with a given OpenGL matrix: pyrender's, for one
    viewport. pose: (4, 4) camera-to-world (OpenGL convention, as pyrender's); matrix: (4, 4),
    perspective (last row (0, 0, -1, 0), x and y rows free of z_eye's constant term) or
    orthographic (last row (0, 0, 0, 1), x and y rows linear in x_eye and y_eye). The kernels
    take x, y and w from it and clip on znear <= -z_eye <= zfar (zfar None: no far plane)."""

    def __init__(self, matrix, pose, znear: float, zfar):
        matrix = np.array(matrix, dtype=np.float64)
        if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
            raise ValueError("the projection must be a finite 4x4 matrix")
        self.matrix = matrix
        if np.allclose(matrix[3], (0.0, 0.0, -1.0, 0.0)):
            if not (matrix[0, 0] > 0 and matrix[1, 1] > 0):
                raise ValueError("a perspective projection needs P00 > 0 and P11 > 0")
            if znear <= 0:
                raise ValueError("a perspective camera needs znear > 0 (pyrender's znear=0 "
                                 "leaves no depth range)")
            super().__init__(pose, 2.0 * math.atan(1.0 / matrix[1, 1]), znear, zfar)
        elif np.allclose(matrix[3], (0.0, 0.0, 0.0, 1.0)):
            base = _RendererCamera.orthographic(1.0 / matrix[0, 0], 1.0 / matrix[1, 1], pose,
                                                znear, zfar)
            self.__dict__.update(base.__dict__)
        else:
            raise ValueError("the projection is neither perspective nor orthographic")

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """The given matrix (aspect is not used: it was made for one viewport)."""
        return self.matrix.copy()

    def view_rays(self, aspect: float) -> np.ndarray:
        """(3, 3) world-space a, b, c with the view direction of NDC (x, y) = x a + y b + c:
        from x_ndc = P00 x_e / d - P02 (and likewise y), d = -z_eye."""
        right, up, forward = self.pose[:3, 0], self.pose[:3, 1], -self.pose[:3, 2]
        if self.projection == "orthographic":
            return np.stack([np.zeros(3), np.zeros(3), forward])
        p = self.matrix
        return np.stack([right / p[0, 0], up / p[1, 1],
                         forward + (p[0, 2] / p[0, 0]) * right + (p[1, 2] / p[1, 1]) * up])


def renderer_camera(camera: Camera, pose, width: int, height: int) -> MatrixCamera:
    """The renderer camera that draws `camera` (a pyrender camera) placed at `pose` (its
    node's world pose) into a width x height viewport with pyrender's projection."""
    return MatrixCamera(camera.get_projection_matrix(width, height), pose, camera.znear, camera.zfar)
