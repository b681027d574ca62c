"""Cameras (OpenGL / pyrender convention: looks down local -Z, +Y up): perspective from a vertical
field of view, perspective from OpenCV intrinsics (`Camera.from_intrinsics`), and orthographic
(`Camera.orthographic`, glTF's); the conversions between OpenCV extrinsics and the OpenGL pose
(`pose_from_cv`, `cv_from_pose`); and the rules that frame a scene's bounds: where the default camera stands (`Camera.framing`,
`Camera.for_bounds`, `view_direction`) and where its clip planes go (`clip_planes`). The command
line frames scenes with these, so a library user who calls them gets the CLI's camera.
"""
from __future__ import annotations

import copy
import math

import numpy as np

DEFAULT_YFOV = math.radians(45.0)
# The smallest half-diagonal a box is given, so that an empty or one-point scene still has a
# camera with znear > 0.
MIN_RADIUS = 1e-9

# OpenCV's camera frame (+X right, +Y down, +Z forward) from the OpenGL one (+X right, +Y up,
# looking down -Z): the y and z axes flip.
_GL_TO_CV = np.diag([1.0, -1.0, -1.0])
PERSPECTIVE = "perspective"
ORTHOGRAPHIC = "orthographic"


def pose_from_cv(R, t) -> np.ndarray:
    """The OpenGL camera-to-world pose ((4, 4) float64, as `Camera(pose=...)` takes) of a camera
    with OpenCV extrinsics R ((3, 3) rotation) and t ((3,)): X_cv = R X_world + t, in OpenCV's
    camera frame (+X right, +Y down, +Z forward). The inverse of `cv_from_pose`."""
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    if R.shape != (3, 3) or t.shape != (3,) or not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))):
        raise ValueError(f"need a finite (3, 3) R and (3,) t, got shapes {R.shape} and {t.shape}")
    pose = np.eye(4)
    # World-to-GL-camera is diag(1, -1, -1) [R | t]; the pose is its inverse.
    pose[:3, :3] = R.T @ _GL_TO_CV
    pose[:3, 3] = -R.T @ t
    return pose


def cv_from_pose(pose) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV extrinsics (R (3, 3) float64, t (3,) float64), X_cv = R X_world + t, of the OpenGL
    camera-to-world `pose` ((4, 4); its rotation part is taken as it is, so pass an orthonormal
    one, e.g. `camera.pose`). The inverse of `pose_from_cv`."""
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError("pose must be a finite 4x4 matrix")
    R = _GL_TO_CV @ pose[:3, :3].T
    return R, -R @ pose[:3, 3]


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


def _rigid_pose(pose) -> np.ndarray:
    """A (4, 4) float64 camera-to-world pose (identity for None) with its rotation part
    orthonormalised: a slightly sheared pose (float noise from a file) still gives a rigid view
    transform; scale in a camera pose has no meaning here."""
    pose = np.eye(4) if pose is None else np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError("camera pose must be a finite 4x4 matrix")
    rot = pose[:3, :3]
    if abs(np.linalg.det(rot)) < 1e-12:
        raise ValueError("camera pose has a singular rotation")
    u, _, vt = np.linalg.svd(rot)
    pose = pose.copy()
    pose[:3, :3] = u @ vt
    return pose


def _clip_distances(znear, zfar, znear_may_be_zero: bool = False) -> tuple[float, float | None]:
    """(znear, zfar) checked: znear > 0 (>= 0 for an orthographic camera), zfar > znear or
    None / infinity (returned as None) for no far plane."""
    znear = float(znear)
    if not (math.isfinite(znear) and (znear > 0 or (znear_may_be_zero and znear == 0))):
        raise ValueError(f"znear must be {'>=' if znear_may_be_zero else '>'} 0, got {znear!r}")
    if zfar is not None:
        zfar = float(zfar)
        if math.isinf(zfar) and zfar > 0:
            zfar = None
        elif not (zfar > znear):
            raise ValueError(f"zfar must be > znear ({znear:g}), got {zfar!r}")
    return znear, zfar


def _positive(name: str, value) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


class Camera:
    """A camera: perspective (`Camera(...)` from a vertical field of view, or
    `Camera.from_intrinsics` from OpenCV's fx, fy, cx, cy) or orthographic
    (`Camera.orthographic`).

    pose: (4, 4) camera-to-world matrix (OpenGL convention: the camera looks down its local
    -Z with +Y up); yfov: vertical field of view in radians; znear > 0; zfar > znear, or None
    for an infinite far plane.

    `projection` is "perspective" or "orthographic". A camera made from intrinsics keeps them
    (`intrinsics`: (fx, fy, cx, cy, width, height), None otherwise) and renders at its own
    image size or the same size scaled (see `K`); its `yfov` is 2 atan(height / (2 fy)), the
    field of view of its focal length. An orthographic camera has `xmag`, `ymag` (half the
    width and height of the view in world units, as glTF's) and `yfov` None.
    """

    def __init__(self, pose=None, yfov: float = DEFAULT_YFOV, znear: float = 0.05,
                 zfar: float | None = 100.0, name: str = ""):
        yfov = float(yfov)
        if not (0.0 < yfov < math.pi):
            raise ValueError(f"yfov must lie in (0, pi) radians, got {yfov!r}")
        self.pose = _rigid_pose(pose)
        self.yfov = yfov
        self.znear, self.zfar = _clip_distances(znear, zfar)
        self.name = name
        self.projection = PERSPECTIVE
        self.intrinsics = None
        self.xmag = self.ymag = None

    @classmethod
    def from_intrinsics(cls, fx: float, fy: float, cx: float, cy: float, width: int, height: int,
                        pose=None, znear: float = 0.05, zfar: float | None = 100.0,
                        name: str = "") -> "Camera":
        """A pinhole camera with OpenCV's intrinsics for a width x height image: a point at
        (X, Y, Z) in OpenCV's camera frame (+X right, +Y down, +Z forward) lands at pixel
        coordinates u = fx X / Z + cx, v = fy Y / Z + cy, where the centre of the top-left pixel
        is (0, 0) (so pixel (i, j) covers [i - 0.5, i + 0.5) x [j - 0.5, j + 0.5)). fx, fy > 0
        in pixels (fx != fy for non-square pixels); cx, cy anywhere (an off-centre principal
        point). No skew.

        pose: (4, 4) camera-to-world in this renderer's OpenGL convention, identity when None
        (`pose_from_cv(R, t)` converts OpenCV extrinsics). znear, zfar: as `Camera`'s.

        The camera renders at width x height, or at a size with the same aspect ratio, where K
        scales with the image (see `K`); any other size is a ValueError."""
        for label, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise ValueError(f"{label} must be a positive integer, got {value!r}")
        fx = _positive("fx", fx)
        fy = _positive("fy", fy)
        cx, cy = float(cx), float(cy)
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise ValueError(f"cx and cy must be finite, got {cx!r}, {cy!r}")
        camera = cls(pose, 2.0 * math.atan(height / (2.0 * fy)), znear, zfar, name)
        camera.intrinsics = (fx, fy, cx, cy, int(width), int(height))
        return camera

    @classmethod
    def orthographic(cls, xmag: float, ymag: float, pose=None, znear: float = 0.0,
                     zfar: float | None = 100.0, name: str = "") -> "Camera":
        """glTF's orthographic camera: the view is the box |x| <= xmag, |y| <= ymag of the
        camera's local frame between the planes z = -znear and z = -zfar (xmag, ymag > 0:
        half the view's width and height in world units; znear >= 0; zfar > znear, or None).
        Every pixel looks along the camera's -Z: its rays are parallel, and so is the view
        vector of the lighting. xmag and ymag are used as they are, whatever the image's
        aspect ratio (pixels are square when width / height = xmag / ymag)."""
        camera = cls.__new__(cls)
        camera.pose = _rigid_pose(pose)
        camera.yfov = None
        camera.znear, camera.zfar = _clip_distances(znear, zfar, znear_may_be_zero=True)
        camera.name = name
        camera.projection = ORTHOGRAPHIC
        camera.intrinsics = None
        camera.xmag = _positive("xmag", xmag)
        camera.ymag = _positive("ymag", ymag)
        return camera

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
        """World-to-camera (4, 4) float64 (OpenGL camera frame)."""
        return np.linalg.inv(self.pose)

    def world_to_camera_cv(self) -> np.ndarray:
        """OpenCV's extrinsics [R | t], (3, 4) float64: X_cv = R X_world + t in OpenCV's camera
        frame (+X right, +Y down, +Z forward). Append the row (0, 0, 0, 1) for a 4 x 4 matrix;
        `pose_from_cv(R, t)` gives the pose back."""
        R, t = cv_from_pose(self.pose)
        return np.concatenate([R, t[:, None]], axis=1)

    def check_image_size(self, width: int, height: int) -> None:
        """Raise ValueError unless this camera can render a width x height image: a camera made
        from intrinsics renders at its own size or one of the same aspect ratio (K scaled);
        the others render at any size."""
        if self.intrinsics is None:
            return
        w0, h0 = self.intrinsics[4:]
        if int(width) * h0 != int(height) * w0:
            raise ValueError(f"this camera's intrinsics are for {w0}x{h0} images; it renders "
                             f"at that size or one of the same aspect ratio (K scaled), not "
                             f"{width}x{height}")

    def _ndc_affine(self, aspect: float) -> tuple[float, float, float, float]:
        """(sx, sy, ox, oy) of a perspective camera for images of width / height = aspect:
        a point of eye depth d = -z_eye lands at x_ndc = sx x_eye / d + ox,
        y_ndc = sy y_eye / d + oy."""
        if self.intrinsics is None:
            f = 1.0 / math.tan(self.yfov / 2.0)
            return f / aspect, f, 0.0, 0.0
        fx, fy, cx, cy, w0, h0 = self.intrinsics
        if not abs(aspect - w0 / h0) <= 1e-9 * (w0 / h0):
            raise ValueError(f"this camera's intrinsics are for {w0}x{h0} images (aspect "
                             f"{w0 / h0:g}), not aspect {aspect:g}")
        # Pixel coordinate u (0 at the centre of the first pixel) is x_s = u + 0.5 on screen.
        return 2.0 * fx / w0, 2.0 * fy / h0, 2.0 * (cx + 0.5) / w0 - 1.0, 1.0 - 2.0 * (cy + 0.5) / h0

    def K(self, width: int, height: int) -> np.ndarray:
        """OpenCV's intrinsic matrix, (3, 3) float64, [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], of
        this camera rendering a width x height image: u = fx X / Z + cx, v = fy Y / Z + cy with
        (0, 0) the centre of the top-left pixel. From yfov: fy = height / (2 tan(yfov / 2)),
        fx = fy (square pixels), the principal point at the image's centre,
        ((width - 1) / 2, (height - 1) / 2). From intrinsics: their own K at their own size; at
        s times that size, fx and fy times s and the principal point scaled about the image's
        corner, c' = (c + 0.5) s - 0.5 (the same view at another resolution); another aspect
        ratio is a ValueError. An orthographic camera has no K (ValueError)."""
        if self.projection == ORTHOGRAPHIC:
            raise ValueError("an orthographic camera has no pinhole intrinsics K")
        self.check_image_size(width, height)
        if self.intrinsics is not None:
            fx, fy, cx, cy, w0, h0 = self.intrinsics
            sw, sh = width / w0, height / h0
            fx, fy, cx, cy = fx * sw, fy * sh, (cx + 0.5) * sw - 0.5, (cy + 0.5) * sh - 0.5
        else:
            fy = height / (2.0 * math.tan(self.yfov / 2.0))
            fx, cx, cy = fy, width / 2.0 - 0.5, height / 2.0 - 0.5
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """The OpenGL projection matrix (4, 4) float64 for images of width / height = aspect.

        Perspective: the (off-centre, for intrinsics) frustum matrix, its infinite-far form when
        zfar is None; w = -z_eye. Orthographic: glTF's matrix, x_ndc = x_eye / xmag,
        y_ndc = y_eye / ymag (aspect is not used), w = 1; with no far plane its z row is the
        limit of zfar -> infinity."""
        n = self.znear
        p = np.zeros((4, 4))
        if self.projection == ORTHOGRAPHIC:
            p[0, 0] = 1.0 / self.xmag
            p[1, 1] = 1.0 / self.ymag
            p[3, 3] = 1.0
            if self.zfar is None:
                p[2, 3] = -1.0
            else:
                p[2, 2] = 2.0 / (n - self.zfar)
                p[2, 3] = (self.zfar + n) / (n - self.zfar)
            return p
        sx, sy, ox, oy = self._ndc_affine(aspect)
        p[0, 0] = sx
        p[0, 2] = -ox
        p[1, 1] = sy
        p[1, 2] = -oy
        p[3, 2] = -1.0
        if self.zfar is None:
            p[2, 2] = -1.0
            p[2, 3] = -2.0 * n
        else:
            fa = self.zfar
            p[2, 2] = (fa + n) / (n - fa)
            p[2, 3] = 2.0 * fa * n / (n - fa)
        return p

    def view_rays(self, aspect: float) -> np.ndarray:
        """(3, 3) float64 rows a, b, c (world space) such that the direction a pixel at NDC
        (x, y) looks along is x a + y b + c (not normalised): for a perspective camera the right
        and up axes divided by the NDC scales and the forward axis moved by the principal
        point's offset; for an orthographic one a = b = 0 and c the forward axis (every ray is
        parallel)."""
        right, up, forward = self.pose[:3, 0], self.pose[:3, 1], -self.pose[:3, 2]
        if self.projection == ORTHOGRAPHIC:
            return np.stack([np.zeros(3), np.zeros(3), forward])
        sx, sy, ox, oy = self._ndc_affine(aspect)
        return np.stack([right / sx, up / sy, forward - (ox / sx) * right - (oy / sy) * up])

    def with_clip_planes(self, znear: float, zfar: float | None) -> "Camera":
        """This camera with other near and far distances (checked as the constructors do)."""
        camera = copy.copy(self)
        camera.znear, camera.zfar = _clip_distances(znear, zfar,
                                                    znear_may_be_zero=self.projection == ORTHOGRAPHIC)
        return camera

    def transformed(self, pose) -> "Camera":
        """This camera placed by an extra (4, 4) world pose (a scene-graph node's)."""
        camera = copy.copy(self)
        camera.pose = _rigid_pose(np.asarray(pose, dtype=np.float64) @ self.pose)
        return camera

    def __repr__(self):
        far = "inf" if self.zfar is None else f"{self.zfar:g}"
        eye = np.round(self.position, 4).tolist()
        if self.projection == ORTHOGRAPHIC:
            lens = f"orthographic xmag={self.xmag:g}, ymag={self.ymag:g}"
        elif self.intrinsics is not None:
            fx, fy, cx, cy, w, h = self.intrinsics
            lens = f"fx={fx:g}, fy={fy:g}, cx={cx:g}, cy={cy:g} for {w}x{h}"
        else:
            lens = f"yfov={math.degrees(self.yfov):.1f} deg"
        return f"Camera(eye={eye}, {lens}, znear={self.znear:g}, zfar={far})"
