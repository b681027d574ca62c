"""Perspective cameras (OpenGL / pyrender convention: looks down local -Z, +Y up)."""
from __future__ import annotations

import math

import numpy as np


class Camera:
    """A perspective camera.

    pose: (4, 4) camera-to-world matrix; yfov: vertical field of view in radians;
    znear > 0; zfar > znear, or None for an infinite far plane.
    """

    def __init__(self, pose=None, yfov: float = math.radians(45.0), znear: float = 0.05,
                 zfar: float | None = 100.0, name: str = ""):
        pose = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ValueError("camera pose must be a finite 4x4 matrix")
        rot = pose[:3, :3]
        if abs(np.linalg.det(rot)) < 1e-12:
            raise ValueError("camera pose has a singular rotation")
        yfov = float(yfov)
        if not (0.0 < yfov < math.pi):
            raise ValueError(f"yfov must lie in (0, pi) radians, got {yfov!r}")
        znear = float(znear)
        if not (np.isfinite(znear) and znear > 0):
            raise ValueError(f"znear must be > 0, got {znear!r}")
        if zfar is not None:
            zfar = float(zfar)
            if math.isinf(zfar):
                zfar = None
            elif not (zfar > znear):
                raise ValueError(f"zfar must be > znear ({znear:g}), got {zfar!r}")
        # Orthonormalise so that a slightly sheared pose (e.g. float noise from a file) still
        # gives a rigid view transform; scale in a camera pose has no meaning here.
        u, _, vt = np.linalg.svd(rot)
        pose = pose.copy()
        pose[:3, :3] = u @ vt
        self.pose = pose
        self.yfov = yfov
        self.znear = znear
        self.zfar = zfar
        self.name = name

    @classmethod
    def look_at(cls, eye, target, up=(0.0, 1.0, 0.0), yfov: float = math.radians(45.0),
                znear: float = 0.05, zfar: float | None = 100.0) -> "Camera":
        """A camera at `eye` looking at `target`, with `up` giving the image's up direction."""
        eye = np.asarray(eye, dtype=np.float64)
        target = np.asarray(target, dtype=np.float64)
        up = np.asarray(up, dtype=np.float64)
        for name, vec in (("eye", eye), ("target", target), ("up", up)):
            if vec.shape != (3,) or not np.all(np.isfinite(vec)):
                raise ValueError(f"{name} must be three finite numbers")
        forward = target - eye
        if np.linalg.norm(forward) == 0:
            raise ValueError("eye and target must differ")
        back = -forward / np.linalg.norm(forward)
        right = np.cross(up, back)
        if np.linalg.norm(right) < 1e-12 * max(1.0, np.linalg.norm(up)):
            raise ValueError("up must not be parallel to the viewing direction")
        right /= np.linalg.norm(right)
        true_up = np.cross(back, right)
        pose = np.eye(4)
        pose[:3, 0] = right
        pose[:3, 1] = true_up
        pose[:3, 2] = back
        pose[:3, 3] = eye
        return cls(pose=pose, yfov=yfov, znear=znear, zfar=zfar)

    @classmethod
    def framing(cls, bounds, yfov: float = math.radians(45.0), aspect: float = 1.0,
                direction=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0), margin: float = 1.05) -> "Camera":
        """A camera that sees the whole box `bounds` ((2, 3) min and max), looking at its centre
        from `direction` (a vector from the centre towards the eye), as close as it can be with
        every corner of the box inside the view (`margin` > 1 leaves a border)."""
        bounds = np.asarray(bounds, dtype=np.float64)
        centre = bounds.mean(axis=0)
        half_diag = max(float(np.linalg.norm(bounds[1] - bounds[0])) / 2.0, 1e-6)
        d = np.asarray(direction, dtype=np.float64)
        d = d / np.linalg.norm(d)
        # The camera's axes for this direction, from look_at's construction.
        axes = cls.look_at(centre + d, centre, up).pose[:3, :3]
        corners = np.array([[bounds[i][0], bounds[j][1], bounds[k][2]]
                            for i in (0, 1) for j in (0, 1) for k in (0, 1)]) - centre
        local = corners @ axes  # x right, y up, z towards the eye
        tan_y = math.tan(yfov / 2.0)
        tan_x = tan_y * aspect
        # A corner at depth (distance - z) is inside when |x| <= tan_x (distance - z), likewise y.
        distance = float(np.max(local[:, 2] + np.maximum(np.abs(local[:, 0]) / tan_x,
                                                          np.abs(local[:, 1]) / tan_y)))
        distance = max(distance * margin, half_diag * 1e-3)
        nearest = distance - half_diag
        znear = max(nearest * 0.5, distance * 1e-3)
        return cls.look_at(centre + d * distance, centre, up, yfov=yfov, znear=znear,
                           zfar=(distance + half_diag) * 2.0)

    @property
    def position(self) -> np.ndarray:
        """World-space eye position, (3,) float64."""
        return self.pose[:3, 3].copy()

    def view_matrix(self) -> np.ndarray:
        """World-to-camera (4, 4) float64."""
        return np.linalg.inv(self.pose)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """The OpenGL perspective matrix (4, 4) float64 for width / height = aspect."""
        f = 1.0 / math.tan(self.yfov / 2.0)
        n = self.znear
        p = np.zeros((4, 4))
        p[0, 0] = f / aspect
        p[1, 1] = f
        p[3, 2] = -1.0
        if self.zfar is None:
            p[2, 2] = -1.0
            p[2, 3] = -2.0 * n
        else:
            fa = self.zfar
            p[2, 2] = (fa + n) / (n - fa)
            p[2, 3] = 2.0 * fa * n / (n - fa)
        return p

    def transformed(self, pose) -> "Camera":
        """This camera placed by an extra (4, 4) world pose (a scene-graph node's)."""
        return Camera(np.asarray(pose) @ self.pose, self.yfov, self.znear, self.zfar, self.name)

    def __repr__(self):
        far = "inf" if self.zfar is None else f"{self.zfar:g}"
        return (f"Camera(eye={np.round(self.position, 4).tolist()}, yfov={math.degrees(self.yfov):.1f} deg, "
                f"znear={self.znear:g}, zfar={far})")
