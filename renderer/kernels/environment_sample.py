"""Environment-map lookups: cube maps (seamless), lat-long maps and sphere maps, unfiltered,
bilinear or mipmapped (trilinear), by a world-space direction.

Packed layout (built by renderer.environment.Environment.packed):
- texels (T, 3) float32: linear texels of every level of every image (one lat-long or sphere
  map, or six cube faces), texel (i, j) of a level at texels[offset + j * w + i];
- levels (L, 3) int64: (offset, width, height) of each packed level.
  Lat-long and sphere map: L = n_levels, level k in row k, base first.
  Cube: L = 6 * n_levels, level k of face f in row f * n_levels + k, faces in GL's order
  0 +X, 1 -X, 2 +Y, 3 -Y, 4 +Z, 5 -Z (GL_TEXTURE_CUBE_MAP_POSITIVE_X + f). Every face is
  square and all six have the same size at each level.
- info (ENV_INFO_FIELDS,) int64: format (ENV_LATLONG | ENV_SPHEREMAP | ENV_CUBE), packed
  levels per image (1 when the pyramid was not packed);
- params (ENV_PARAM_FIELDS,) float64: cos and sin of the rotation about +Y, intensity.

Row order. Packed row j of a level covers [j / h, (j + 1) / h) of the format's vertical
coordinate:
- lat-long and sphere map: v (resp. GL's t), which grows UP the picture, so packed row 0 is the
  image's bottom row (as renderer/kernels/texture_sample.py stores textures);
- cube faces: GL's t, which grows DOWN the face picture (a face image stored top row first is
  handed to glTexImage2D as it is: its first row is t = 0), so packed row 0 is the face's top
  row. s grows to the right in every format.

Conventions (docs/conventions.md#environment-maps), for a lookup direction d after the rotation:
- cube: the GL major-axis table (OpenGL 4.6 §8.13); ties go z over y over x;
      face  ma   sc    tc          s = (sc / |ma| + 1) / 2,  t = (tc / |ma| + 1) / 2
      +X    rx   -rz   -ry
      -X    rx   +rz   -ry
      +Y    ry   +rx   +rz
      -Y    ry   +rx   -rz
      +Z    rz   +rx   -ry
      -Z    rz   -rx   -ry
  Bilinear taps that fall off a face are fetched from the neighbouring face, as
  GL_TEXTURE_CUBE_MAP_SEAMLESS: the tap's texel centre is turned into a direction and
  projected again. A tap off two edges (a cube corner) takes the mean of the three texels
  that meet at that corner.
- lat-long: u = 0.5 + atan2(d.x, -d.z) / 2π (wraps), v = 0.5 + asin(d.y / |d|) / π (clamps);
  the image's top row is v = 1, its centre looks down -Z, +X is at u = 0.75.
- sphere map: the classic GL sphere map of a mirror ball photographed looking down -Z, the
  world direction taken as GL's eye-space reflection vector r: m = 2 sqrt(rx² + ry² + (rz + 1)²),
  s = rx / m + 1/2, t = ry / m + 1/2 (clamped). +Z (straight back at the camera) is the centre
  of the picture, -Z is the rim; exactly -Z is read at (s, t) = (1, 1/2).
- rotation θ (radians here; degrees in the Python API) about +Y turns the environment
  counter-clockwise seen from above: a lookup reads the map at R_y(-θ) d. The derivatives of d
  are rotated alike. The returned colour is multiplied by the intensity.

Level of detail, from the screen-space derivatives dd/dx and dd/dy of the (unrotated, not
necessarily unit) lookup direction: the exact Jacobian of the map's (s, t) or (u, v) with
respect to d (GL 4.6 §8.14.1's cube formula, ∂s/∂x = (∂sc/∂x |ma| - sc ∂|ma|/∂x) / (2 ma²);
for lat-long the footprint's true extent on the sphere, latlong_footprint), scaled to
base-level texels; rho = max of the two footprint lengths and lambda = log2(rho), as for
textures. Trilinear filtering blends levels floor(lambda) and the next with
texture_sample.trilinear's weight 2^(lambda - d) - 1, both read off rho's binary exponent and
mantissa (texture_sample.exponent_levels: no logarithm or power per lookup).

A direction that is zero or not finite reads black (0, 0, 0).
"""
import functools
import math

import numpy as np

from .jit import kernel
from .texture_sample import (WRAP_CLAMP, WRAP_REPEAT, bilinear_level, exponent_levels,
                             nearest_level, trilinear_blend)

from .layout import (EI_FORMAT, EI_LEVELS, ENV_CUBE, ENV_FILTER_BILINEAR,  # noqa: F401
                     ENV_FILTER_NEAREST, ENV_FILTER_TRILINEAR, ENV_INFO_FIELDS, ENV_LATLONG,
                     ENV_PARAM_FIELDS, ENV_SPHEREMAP, EP_COS, EP_INTENSITY, EP_SIN)

FACE_POS_X = 0
FACE_NEG_X = 1
FACE_POS_Y = 2
FACE_NEG_Y = 3
FACE_POS_Z = 4
FACE_NEG_Z = 5

TWO_PI = 2.0 * math.pi
# Footprints beyond this many texels (at a pole, on the sphere map's rim, or inf) take the
# coarsest level.
HUGE_FOOTPRINT = 1e15
TINY = 1e-300


# --- cube maps -----------------------------------------------------------------------------

@kernel
def cube_face(dx, dy, dz):
    """The GL face (0 +X, 1 -X, 2 +Y, 3 -Y, 4 +Z, 5 -Z) of direction d: the axis of largest
    magnitude, ties going z over y over x."""
    ax = abs(dx)
    ay = abs(dy)
    az = abs(dz)
    if az >= ay and az >= ax:
        return FACE_POS_Z if dz >= 0.0 else FACE_NEG_Z
    if ay >= ax:
        return FACE_POS_Y if dy >= 0.0 else FACE_NEG_Y
    return FACE_POS_X if dx >= 0.0 else FACE_NEG_X


@kernel
def face_coords(face, x, y, z):
    """(sc, tc, |ma|) of vector (x, y, z) by `face`'s row of the GL table. Linear in (x, y, z)
    for a fixed face (|ma| is the face axis' component with the face's sign), so it also maps
    derivative vectors."""
    if face == FACE_POS_X:
        return -z, -y, x
    if face == FACE_NEG_X:
        return z, -y, -x
    if face == FACE_POS_Y:
        return x, z, y
    if face == FACE_NEG_Y:
        return x, -z, -y
    if face == FACE_POS_Z:
        return x, -y, z
    return -x, -y, -z


@kernel
def cube_direction(face, sc, tc):
    """The direction with |ma| = 1 whose (sc, tc) on `face` are the given ones: the inverse of
    face_coords (sc, tc may lie outside [-1, 1], beyond the face's edges)."""
    if face == FACE_POS_X:
        return 1.0, -tc, -sc
    if face == FACE_NEG_X:
        return -1.0, -tc, sc
    if face == FACE_POS_Y:
        return sc, 1.0, tc
    if face == FACE_NEG_Y:
        return sc, -1.0, -tc
    if face == FACE_POS_Z:
        return sc, -tc, 1.0
    return -sc, -tc, -1.0


@kernel
def cube_face_uv(dx, dy, dz):
    """(face, s, t) of direction d by the GL table: s = (sc / |ma| + 1) / 2 grows to the right
    of the face picture and t = (tc / |ma| + 1) / 2 grows down it (t = 0 is the top row)."""
    face = cube_face(dx, dy, dz)
    sc, tc, ma = face_coords(face, dx, dy, dz)
    return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0)


@kernel
def _texel(texels, p):
    return np.float64(texels[p, 0]), np.float64(texels[p, 1]), np.float64(texels[p, 2])


@kernel
def _cube_edge_tap(texels, levels, n_levels, lv, face, i, j, n):
    """Texel (i, j) of `face` at level lv where at most one of i, j lies outside [0, n): the
    texel of the face across that edge whose area holds the tap's texel centre."""
    sc = 2.0 * (i + 0.5) / n - 1.0
    tc = 2.0 * (j + 0.5) / n - 1.0
    x, y, z = cube_direction(face, sc, tc)
    f2 = cube_face(x, y, z)
    sc2, tc2, ma2 = face_coords(f2, x, y, z)
    i2 = min(max(int(math.floor(0.5 * (sc2 / ma2 + 1.0) * n)), 0), n - 1)
    j2 = min(max(int(math.floor(0.5 * (tc2 / ma2 + 1.0) * n)), 0), n - 1)
    return _texel(texels, levels[f2 * n_levels + lv, 0] + j2 * n + i2)


@kernel
def _cube_tap(texels, levels, n_levels, lv, face, i, j, n):
    """Texel (i, j) of `face` at level lv, for i, j in [-1, n]: off one edge it comes from the
    neighbouring face; off two (a corner) it is the mean of the three texels at the corner."""
    in_i = 0 <= i < n
    in_j = 0 <= j < n
    if in_i and in_j:
        return _texel(texels, levels[face * n_levels + lv, 0] + j * n + i)
    if in_i or in_j:
        return _cube_edge_tap(texels, levels, n_levels, lv, face, i, j, n)
    ic = min(max(i, 0), n - 1)
    jc = min(max(j, 0), n - 1)
    r0, g0, b0 = _texel(texels, levels[face * n_levels + lv, 0] + jc * n + ic)
    r1, g1, b1 = _cube_edge_tap(texels, levels, n_levels, lv, face, i, jc, n)
    r2, g2, b2 = _cube_edge_tap(texels, levels, n_levels, lv, face, ic, j, n)
    third = 1.0 / 3.0
    return (r0 + r1 + r2) * third, (g0 + g1 + g2) * third, (b0 + b1 + b2) * third


@kernel
def cube_nearest(texels, levels, n_levels, lv, face, s, t):
    """GL NEAREST on level lv of `face`: the texel containing (s, t), clamped to the face."""
    n = levels[face * n_levels + lv, 1]
    i = min(max(int(math.floor(s * n)), 0), n - 1)
    j = min(max(int(math.floor(t * n)), 0), n - 1)
    return _texel(texels, levels[face * n_levels + lv, 0] + j * n + i)


@kernel
def cube_bilinear(texels, levels, n_levels, lv, face, s, t):
    """Seamless GL LINEAR on level lv of `face` at (s, t) in [0, 1]: taps floor(s n - 0.5) and
    the next in each axis, those off the face fetched across its edges."""
    row = face * n_levels + lv
    n = levels[row, 1]
    x = s * n - 0.5
    y = t * n - 0.5
    fx = math.floor(x)
    fy = math.floor(y)
    ax = x - fx
    ay = y - fy
    i0 = int(fx)
    j0 = int(fy)
    w00 = (1.0 - ax) * (1.0 - ay)
    w10 = ax * (1.0 - ay)
    w01 = (1.0 - ax) * ay
    w11 = ax * ay
    if i0 >= 0 and j0 >= 0 and i0 + 1 < n and j0 + 1 < n:
        p = levels[row, 0] + j0 * n + i0
        r = (w00 * texels[p, 0] + w10 * texels[p + 1, 0]
             + w01 * texels[p + n, 0] + w11 * texels[p + n + 1, 0])
        g = (w00 * texels[p, 1] + w10 * texels[p + 1, 1]
             + w01 * texels[p + n, 1] + w11 * texels[p + n + 1, 1])
        b = (w00 * texels[p, 2] + w10 * texels[p + 1, 2]
             + w01 * texels[p + n, 2] + w11 * texels[p + n + 1, 2])
        return r, g, b
    r00, g00, b00 = _cube_tap(texels, levels, n_levels, lv, face, i0, j0, n)
    r10, g10, b10 = _cube_tap(texels, levels, n_levels, lv, face, i0 + 1, j0, n)
    r01, g01, b01 = _cube_tap(texels, levels, n_levels, lv, face, i0, j0 + 1, n)
    r11, g11, b11 = _cube_tap(texels, levels, n_levels, lv, face, i0 + 1, j0 + 1, n)
    return (w00 * r00 + w10 * r10 + w01 * r01 + w11 * r11,
            w00 * g00 + w10 * g10 + w01 * g01 + w11 * g11,
            w00 * b00 + w10 * b10 + w01 * b01 + w11 * b11)


@kernel
def cube_trilinear(texels, levels, n_levels, face, s, t, level, f):
    """Mipmapped seamless trilinear on `face`: bilinear on level `level` blended with the next
    by weight f (texture_sample.exponent_levels gives both from the footprint)."""
    r0, g0, b0 = cube_bilinear(texels, levels, n_levels, level, face, s, t)
    if f == 0.0:
        return r0, g0, b0
    r1, g1, b1 = cube_bilinear(texels, levels, n_levels, level + 1, face, s, t)
    return r0 + f * (r1 - r0), g0 + f * (g1 - g0), b0 + f * (b1 - b0)


@kernel
def _footprint(ux, vx, uy, vy):
    """rho = max(|(ux, vx)|, |(uy, vy)|) (derivatives in texels): +inf for a huge, infinite or
    NaN one."""
    rho = max(math.sqrt(ux * ux + vx * vx), math.sqrt(uy * uy + vy * vy))
    if not (rho < HUGE_FOOTPRINT):  # also NaN
        return math.inf
    return rho


@kernel
def _lambda(rho):
    """log2 of a footprint rho (_footprint): -inf for no footprint, +inf for an infinite one."""
    if rho > 0.0:
        return math.log2(rho)
    return -math.inf


@kernel
def cube_lod(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, size):
    """Level of detail lambda = log2 rho of cube_footprint."""
    return _lambda(cube_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, size))


@kernel
def cube_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, size):
    """Footprint rho (base texels) of a cube lookup along d with screen derivatives dd/dx, dd/dy, on
    faces `size` texels wide at the base: GL 4.6 §8.14.1's derivatives of s and t on the face
    of d, ∂s/∂x = (∂sc/∂x |ma| - sc ∂|ma|/∂x) / (2 ma²), in texels. At a face's centre this
    is |dd| / |ma| * size / 2 for dd across the axis."""
    face = cube_face(dx, dy, dz)
    sc, tc, ma = face_coords(face, dx, dy, dz)
    scx, tcx, max_ = face_coords(face, dxdx, dydx, dzdx)
    scy, tcy, may = face_coords(face, dxdy, dydy, dzdy)
    k = 0.5 * size / (ma * ma)
    ux = (scx * ma - sc * max_) * k
    vx = (tcx * ma - tc * max_) * k
    uy = (scy * ma - sc * may) * k
    vy = (tcy * ma - tc * may) * k
    return _footprint(ux, vx, uy, vy)


# --- lat-long maps -------------------------------------------------------------------------

@kernel
def latlong_uv(dx, dy, dz):
    """(u, v) of direction d: u = 0.5 + atan2(dx, -dz) / 2π, v = 0.5 + asin(dy / |d|) / π."""
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    sy = min(max(dy / length, -1.0), 1.0)
    return 0.5 + math.atan2(dx, -dz) / TWO_PI, 0.5 + math.asin(sy) / math.pi


@kernel
def _unit_derivative(nx, ny, nz, length, ax, ay, az):
    """Derivative of d / |d| for a derivative (ax, ay, az) of d, with n = d / |d|."""
    dot = nx * ax + ny * ay + nz * az
    return (ax - nx * dot) / length, (ay - ny * dot) / length, (az - nz * dot) / length


@kernel
def latlong_lod(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width, height):
    """Level of detail lambda = log2 rho of latlong_footprint."""
    return _lambda(latlong_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width,
                                     height))


@kernel
def latlong_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width, height):
    """Footprint rho (base texels) of a lat-long lookup on a width x height base level, from the
    footprint's true extent on the sphere: with n the unit direction and dn its derivative (a
    tangent of the sphere), its east component (along the parallel: the longitude's change
    times cos(latitude)) in texels of width / 2π per radian and its north component (the
    latitude's change) in texels of height / π per radian. The texture's own du, which is the
    east arc over cos(latitude), grows without bound towards the poles, where the map's texels
    crowd together: a footprint there read the coarsest level. The north component is taken
    as what the east one leaves of |dn|, which holds at the pole itself, where east and north
    have no direction."""
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    nx = dx / length
    ny = dy / length
    nz = dz / length
    ax, ay, az = _unit_derivative(nx, ny, nz, length, dxdx, dydx, dzdx)
    bx, by, bz = _unit_derivative(nx, ny, nz, length, dxdy, dydy, dzdy)
    ring = math.sqrt(nx * nx + nz * nz)  # cos latitude
    ex = 0.0; ez = 0.0  # the unit east vector (-nz, 0, nx) / ring; none at a pole
    if ring > 1e-12:
        ex = -nz / ring
        ez = nx / ring
    a_east = ax * ex + az * ez
    b_east = bx * ex + bz * ez
    a_north = math.sqrt(max(ax * ax + ay * ay + az * az - a_east * a_east, 0.0))
    b_north = math.sqrt(max(bx * bx + by * by + bz * bz - b_east * b_east, 0.0))
    ku = width / TWO_PI
    kv = height / math.pi
    return _footprint(a_east * ku, a_north * kv, b_east * ku, b_north * kv)


# --- sphere maps ---------------------------------------------------------------------------

@kernel
def spheremap_uv(dx, dy, dz):
    """(s, t) of direction d by GL's sphere-map formula for the unit reflection vector r = d / |d|:
    m = 2 sqrt(rx² + ry² + (rz + 1)²), s = rx / m + 1/2, t = ry / m + 1/2 (t grows up)."""
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    rx = dx / length
    ry = dy / length
    rz = dz / length
    if rx == 0.0 and ry == 0.0 and rz < 0.0:
        return 1.0, 0.5  # exactly -Z: the whole rim; one point of it
    m = 2.0 * math.sqrt(rx * rx + ry * ry + (rz + 1.0) * (rz + 1.0))
    return rx / m + 0.5, ry / m + 0.5


@kernel
def spheremap_lod(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width, height):
    """Level of detail lambda = log2 rho of spheremap_footprint."""
    return _lambda(spheremap_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width,
                                       height))


@kernel
def spheremap_footprint(dx, dy, dz, dxdx, dydx, dzdx, dxdy, dydy, dzdy, width, height):
    """Footprint rho (base texels) of a sphere-map lookup: the Jacobian of (s, t) with respect to the
    unit direction, ds = dr_x / m - r_x dm / m², dm = 4 (r · dr + dr_z) / m, in texels."""
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    rx = dx / length
    ry = dy / length
    rz = dz / length
    m = max(2.0 * math.sqrt(rx * rx + ry * ry + (rz + 1.0) * (rz + 1.0)), TINY)
    ax, ay, az = _unit_derivative(rx, ry, rz, length, dxdx, dydx, dzdx)
    bx, by, bz = _unit_derivative(rx, ry, rz, length, dxdy, dydy, dzdy)
    dmx = 4.0 * (rx * ax + ry * ay + (rz + 1.0) * az) / m
    dmy = 4.0 * (rx * bx + ry * by + (rz + 1.0) * bz) / m
    m2 = m * m
    return _footprint((ax * m - rx * dmx) / m2 * width, (ay * m - ry * dmx) / m2 * height,
                      (bx * m - rx * dmy) / m2 * width, (by * m - ry * dmy) / m2 * height)


# --- dispatch ------------------------------------------------------------------------------

ALL_FORMATS = 1 << ENV_LATLONG | 1 << ENV_SPHEREMAP | 1 << ENV_CUBE
ALL_ENV_FILTERS = 1 << ENV_FILTER_NEAREST | 1 << ENV_FILTER_BILINEAR | 1 << ENV_FILTER_TRILINEAR


@functools.lru_cache(maxsize=None)
def make_sample_environment(formats: int, filters: int, inline: bool = False):
    """sample_environment compiled for the formats (bits 1 << ENV_LATLONG, ENV_SPHEREMAP,
    ENV_CUBE) and filters (bits 1 << ENV_FILTER_*) in the sets only: a frame compiles the
    lookups of its own environment. An environment or filter outside the sets reads as the
    last one that is in them. inline: inlined into its callers in Numba's IR (the skybox row
    and the reflection, one call site each)."""
    CUBE = bool(formats & (1 << ENV_CUBE))
    LATLONG = bool(formats & (1 << ENV_LATLONG))
    SPHERE = bool(formats & (1 << ENV_SPHEREMAP))
    LATLONG_ONLY = LATLONG and not SPHERE
    CUBE_ONLY = CUBE and not (LATLONG or SPHERE)
    NEAREST = bool(filters & (1 << ENV_FILTER_NEAREST))
    BILINEAR = bool(filters & (1 << ENV_FILTER_BILINEAR))
    NO_TRILINEAR = not filters & (1 << ENV_FILTER_TRILINEAR)

    @kernel(inline=inline)
    def sample_environment(texels, levels, info, params, dx, dy, dz,
                           dxdx, dydx, dzdx, dxdy, dydy, dzdy, filter_mode):
        """Linear RGB (float64) of the environment along world direction d, times its intensity.

        dd/dx = (dxdx, dydx, dzdx) and dd/dy = (dxdy, dydy, dzdy) are the screen-space
        derivatives of d (per pixel), used by ENV_FILTER_TRILINEAR only; zeros read the base
        level. filter_mode is ENV_FILTER_NEAREST, ENV_FILTER_BILINEAR (base level) or
        ENV_FILTER_TRILINEAR.
        """
        c = params[EP_COS]
        sn = params[EP_SIN]
        k = params[EP_INTENSITY]
        # The environment turned by +θ about +Y: read it at R_y(-θ) d.
        x = c * dx - sn * dz
        z = sn * dx + c * dz
        y = dy
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return 0.0, 0.0, 0.0
        if x == 0.0 and y == 0.0 and z == 0.0:
            return 0.0, 0.0, 0.0
        fmt = info[EI_FORMAT]
        n_levels = info[EI_LEVELS]
        ax = c * dxdx - sn * dzdx
        az = sn * dxdx + c * dzdx
        bx = c * dxdy - sn * dzdy
        bz = sn * dxdy + c * dzdy
        # Conditions start with a captured constant, which Numba prunes on before typing.
        if CUBE_ONLY or (CUBE and fmt == ENV_CUBE):
            face, s, t = cube_face_uv(x, y, z)
            if NEAREST and filter_mode == ENV_FILTER_NEAREST:
                r, g, b = cube_nearest(texels, levels, n_levels, 0, face, s, t)
            elif NO_TRILINEAR or (BILINEAR and filter_mode == ENV_FILTER_BILINEAR):
                r, g, b = cube_bilinear(texels, levels, n_levels, 0, face, s, t)
            else:
                rho = cube_footprint(x, y, z, ax, dydx, az, bx, dydy, bz, np.float64(levels[0, 1]))
                level, f = exponent_levels(0, n_levels, rho)
                r, g, b = cube_trilinear(texels, levels, n_levels, face, s, t, level, f)
            return r * k, g * k, b * k
        if LATLONG_ONLY or (LATLONG and fmt == ENV_LATLONG):
            latlong = True
            u, v = latlong_uv(x, y, z)
            ws = WRAP_REPEAT
        else:
            latlong = False
            u, v = spheremap_uv(x, y, z)
            ws = WRAP_CLAMP
        if NEAREST and filter_mode == ENV_FILTER_NEAREST:
            r, g, b = nearest_level(texels, levels, 0, ws, WRAP_CLAMP, u, v)
        elif NO_TRILINEAR or (BILINEAR and filter_mode == ENV_FILTER_BILINEAR):
            r, g, b = bilinear_level(texels, levels, 0, ws, WRAP_CLAMP, u, v)
        else:
            w0 = np.float64(levels[0, 1])
            h0 = np.float64(levels[0, 2])
            if LATLONG_ONLY:
                rho = latlong_footprint(x, y, z, ax, dydx, az, bx, dydy, bz, w0, h0)
            elif latlong:
                rho = latlong_footprint(x, y, z, ax, dydx, az, bx, dydy, bz, w0, h0)
            else:
                rho = spheremap_footprint(x, y, z, ax, dydx, az, bx, dydy, bz, w0, h0)
            level, f = exponent_levels(0, n_levels, rho)
            r, g, b = trilinear_blend(texels, levels, level, f, ws, WRAP_CLAMP, u, v)
        return r * k, g * k, b * k

    return sample_environment


sample_environment = make_sample_environment(ALL_FORMATS, ALL_ENV_FILTERS)  # for tests and tools


@kernel
def sample_environment_many(texels, levels, info, params, dirs, ddx, ddy, filter_mode, out):
    """sample_environment for each row of dirs (n, 3) with derivatives ddx, ddy (n, 3) (may be
    zeros), written to out (n, 3) float32 or float64. For background passes and tests."""
    for q in range(dirs.shape[0]):
        r, g, b = sample_environment(texels, levels, info, params,
                                     dirs[q, 0], dirs[q, 1], dirs[q, 2],
                                     ddx[q, 0], ddx[q, 1], ddx[q, 2],
                                     ddy[q, 0], ddy[q, 1], ddy[q, 2], filter_mode)
        out[q, 0] = r
        out[q, 1] = g
        out[q, 2] = b
