"""Perspective cameras (OpenGL / pyrender convention: looks down local -Z, +Y up), and the rules
that frame a scene's bounds: where the default camera stands (`Camera.framing`,
`Camera.for_bounds`, `view_direction`) and where its clip planes go (`clip_planes`). The command
line frames scenes with these, so a library user who calls them gets the CLI's camera.
"""
from __future__ import annotations

import math

import numpy as np

DEFAULT_YFOV = math.radians(45.0)
# The smallest half-diagonal a box is given, so that an empty or one-point scene still has a
# camera with znear > 0.
MIN_RADIUS = 1e-9


def bounds_sphere(bounds) -> tuple[np.ndarray, float]:
    """The centre ((3,) float64) and radius (float, at least MIN_RADIUS) of the sphere around the
    box `bounds` ((2, 3) min and max, e.g. `Scene.bounds()`): its centre and half-diagonal."""
    bounds = np.asarray(bounds, dtype=np.float64)
    if bounds.shape != (2, 3) or not np.all(np.isfinite(bounds)):
        raise ValueError(f"bounds must be a finite (2, 3) array of min and max, got shape {bounds.shape}")
    radius = max(float(np.linalg.norm(bounds[1] - bounds[0])) / 2.0, MIN_RADIUS)
    return bounds.mean(axis=0), radius


def view_direction(azimuth: float, elevation: float) -> np.ndarray:
    """The unit vector ((3,) float64) from a scene's centre towards an eye at `azimuth` degrees
    about +Y (0 on +Z, 90 on +X) and `elevation` degrees above the XZ plane (in (-90, 90)): the
    CLI's `--view AZ,EL`. (0, 0) is +Z, the framing camera's default."""
    if not -90.0 < elevation < 90.0:
        raise ValueError(f"elevation must lie in (-90, 90) degrees, got {elevation!r}")
    az, el = math.radians(azimuth), math.radians(elevation)
    return np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])


def clip_planes(distance: float, radius: float, znear: float | None = None) -> tuple[float, float]:
    """(znear, zfar) as floats for an eye `distance` from the centre of a bounding sphere of
    `radius` > 0, so that everything inside the sphere lies between the planes.

    znear, when not given, is half the distance to the sphere (the nearest geometry can be),
    but at least 1e-4 of the distance to its far side, so that an eye inside the bounds still
    has a near plane in proportion to the scene. zfar is twice the distance to the sphere's far
    side, and at least 4 znear (which only a given znear can reach)."""
    distance, radius = float(distance), float(radius)
    if not (distance >= 0.0 and radius > 0.0 and math.isfinite(distance + radius)):
        raise ValueError(f"need distance >= 0 and radius > 0, got {distance!r}, {radius!r}")
    far_side = distance + radius
    if znear is None:
        znear = max((distance - radius) * 0.5, far_side * 1e-4)
    return float(znear), max(far_side * 2.0, float(znear) * 4.0)


class Camera:
    """A perspective camera.

    pose: (4, 4) camera-to-world matrix; yfov: vertical field of view in radians;
    znear > 0; zfar > znear, or None for an infinite far plane.
    """

    def __init__(self, pose=None, yfov: float = DEFAULT_YFOV, znear: float = 0.05,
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
    def look_at(cls, eye, target, up=(0.0, 1.0, 0.0), yfov: float = DEFAULT_YFOV,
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
    def framing(cls, bounds, yfov: float = DEFAULT_YFOV, aspect: float = 1.0,
                direction=(0.0, 0.0, 1.0), up=(0.0, 1.0, 0.0), margin: float = 1.05) -> "Camera":
        """A camera that sees the whole box `bounds` ((2, 3) min and max), looking at its centre
        from `direction` (a (3,) vector from the centre towards the eye), as close as it can be
        with every corner of the box inside the view (`margin` > 1 leaves a border). znear and
        zfar follow `clip_planes` from the eye's distance to the box's centre."""
        centre, half_diag = bounds_sphere(bounds)
        bounds = np.asarray(bounds, dtype=np.float64)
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
        znear, zfar = clip_planes(distance, half_diag)
        return cls.look_at(centre + d * distance, centre, up, yfov=yfov, znear=znear, zfar=zfar)

    @classmethod
    def for_bounds(cls, bounds, aspect: float = 1.0, yfov: float = DEFAULT_YFOV, eye=None,
                   target=None, up=(0.0, 1.0, 0.0), direction=None, znear: float | None = None,
                   zfar: float | None = None) -> "Camera":
        """The camera the command line renders with when the scene file's cameras are not used:
        the framing camera of `bounds` ((2, 3) min and max, e.g. `Scene.bounds()`), moved or
        aimed by whichever of the other arguments are given.

        aspect: width / height of the image; yfov: radians. eye, target, up, direction:
        (3,) vectors. With no eye: `Camera.framing` from `direction` (default +Z;
        `view_direction(az, el)` gives one from angles), its eye then shifted along with
        `target` when one is given (the same view of the scene, aimed at `target`). With an
        eye: a camera at `eye` looking at `target`, by default the centre of `bounds`; giving
        `direction` as well is a ValueError. znear and zfar: the planes' distances, None for
        `clip_planes`' rule from the eye's distance to the bounds' centre; zfar=math.inf for no
        far plane."""
        centre, radius = bounds_sphere(bounds)
        if eye is not None and direction is not None:
            raise ValueError("direction places the framing camera: give eye or direction, not both")
        if eye is None:
            framing = cls.framing(bounds, yfov, aspect, up=up,
                                  direction=(0.0, 0.0, 1.0) if direction is None else direction)
            if target is None and znear is None and zfar is None:
                return framing
            target = centre if target is None else np.asarray(target, dtype=np.float64)
            eye = framing.position - centre + target
        else:
            eye = np.asarray(eye, dtype=np.float64)
            target = centre if target is None else np.asarray(target, dtype=np.float64)
        near, far = clip_planes(float(np.linalg.norm(eye - centre)), radius, znear)
        return cls.look_at(eye, target, up, yfov=yfov, znear=near, zfar=far if zfar is None else zfar)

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
