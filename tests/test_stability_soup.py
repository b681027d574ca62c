"""Stability: random triangle soups (hypothesis) against the float64 ray caster.

1 to 30 random triangles (random sizes from slivers to half the screen, random depths 0.3-40 per
vertex, so they interpenetrate; partly off screen; strips sharing edges, vertices on pixel
centres, coplanar overlaps), random materials and normals, a random camera pose; rendered at
48 x 40 and compared with tests/reference_renderer.py.

Coverage must be IDENTICAL: the reference casts rays at the very triangles the rasteriser
draws -- each vertex moved to the kernel's snapped 1/256-pixel position, emulated bit for bit
(stability_scenes.kernel_snapped_screen: float64 camera-relative position, float32 clip
coordinates, float64 divide, round) -- so the only pixels where the two may legitimately
disagree are
  * pixel centres within 1e-6 px of a snapped edge (exactly on it is the top-left rule's call,
    the reference counts both sides), and
  * depth ties: the nearest and second-nearest triangles at the pixel within 1e-6 relative in
    eye depth (the kernel orders float32 1/w through float32 vertex w, ~1.2e-7 relative each;
    the reference orders float64 depths, lower index first on exact ties).
Both are computed from the geometry in float64 and excluded explicitly; the excluded fraction
is asserted <= 5 % (measured up to ~2 %: a horizontal edge between pixel-centre vertices puts a
run of a row's centres exactly on it), and triangle ids must be equal on every other pixel
(0 mismatches).

Shading is compared with reference_render(..., snap_bits=8) (barycentrics of the snapped
triangle, shading from the unsnapped vertices, as the rasteriser does) on every pixel where both
show the same triangle outside the exclusions: linear colour within 1e-3 absolute on all of them.
"""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import renderer as rd
from reference_renderer import cast, reference_render
from stability_scenes import (assert_finite, edge_distance_px, per_triangle_depths,
                              snapped_eye_triangles)

W, H = 48, 40
EDGE_EPS = 1e-6          # pixels
TIE_RTOL = 1e-6          # relative eye depth


def soup(rng, n, yfov):
    """n random eye-space triangles inside the view volume (beyond znear = 0.1). Some share an
    edge with the previous one (a strip: shared-edge ties), some have their vertices on pixel
    centres (edges through pixel centres: top-left-rule ties), some are slivers, some lie in the
    previous one's plane (depth ties)."""
    tan_y = math.tan(yfov / 2)
    tan_x = tan_y * W / H
    to_eye = lambda ndc, d: np.column_stack([ndc[:, 0] * tan_x * d, ndc[:, 1] * tan_y * d, -d])
    tris = []
    for k in range(n):
        mode = rng.choice(["free", "strip", "aligned", "sliver", "coplanar"], p=[0.4, 0.2, 0.2, 0.1, 0.1])
        if k == 0 and mode in ("strip", "coplanar"):
            mode = "free"
        c = rng.uniform(-1.0, 1.0, 2)
        size = math.exp(rng.uniform(math.log(0.05), math.log(1.0)))
        ndc = np.clip(c + rng.normal(0, size, (3, 2)), -1.6, 1.6)
        d = math.exp(rng.uniform(math.log(0.3), math.log(40.0))) * rng.uniform(0.6, 1.6, 3)
        if mode == "aligned":                                     # vertices on pixel centres
            px = np.round((ndc[:, 0] + 1) / 2 * W - 0.5) + 0.5
            py = np.round((1 - ndc[:, 1]) / 2 * H - 0.5) + 0.5
            ndc = np.column_stack([2 * px / W - 1, 1 - 2 * py / H])
        if mode == "sliver":
            ndc[2] = ndc[0] + (ndc[1] - ndc[0]) * rng.random() + rng.normal(0, 1e-4, 2)
        tri = to_eye(ndc, d)
        if mode == "strip":                                       # shares the previous edge 1-2
            prev = tris[-1]
            tri = np.array([prev[2], prev[1], tri[2]])
        if mode == "coplanar":                                    # in the previous triangle's plane
            prev = tris[-1]
            a, b = rng.uniform(-0.5, 1.5, (2, 3))
            tri = prev[0] + a[:, None] * (prev[1] - prev[0]) + b[:, None] * (prev[2] - prev[0])
            if np.any(-tri[:, 2] < 0.2):
                tri = to_eye(ndc, d)
        tris.append(tri)
    return np.array(tris)


@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 30),
       shading=st.sampled_from(["flat", "gouraud", "phong"]), with_normals=st.booleans(),
       eye=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5)),
       look=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda v: sum(x * x for x in v) > 0.1))
def test_random_soup_coverage_and_shading_match_reference(seed, n, shading, with_normals, eye, look):
    rng = np.random.default_rng(seed)
    yfov = math.radians(rng.uniform(30, 80))
    up = (0.0, 1.0, 0.0) if abs(look[1]) < 0.9 * math.sqrt(sum(x * x for x in look)) else (1.0, 0.0, 0.0)
    cam = rd.Camera.look_at(eye=eye, target=np.add(eye, look), up=up, yfov=yfov, znear=0.1, zfar=100.0)
    tris_eye = soup(rng, n, yfov)
    tris_world = tris_eye @ cam.pose[:3, :3].T + cam.pose[:3, 3]
    scene = rd.Scene(ambient=(0.3, 0.3, 0.3), background=(0.05, 0.05, 0.05))
    for t in tris_world:
        normals = rng.normal(size=(3, 3)) if with_normals else None
        mat = rd.Material(ambient=tuple(rng.uniform(0, 0.3, 3)), diffuse=tuple(rng.uniform(0.1, 0.9, 3)),
                          specular=tuple(rng.uniform(0, 0.5, 3)), shininess=float(rng.uniform(1, 60)))
        scene.add(rd.Mesh(t, [[0, 1, 2]], normals=normals, material=mat))
    scene.add(rd.PointLight(cam.pose[:3, 3] + rng.uniform(-3, 3, 3), tuple(rng.uniform(1, 10, 3))))
    scene.add(rd.DirectionalLight(tuple(rng.normal(size=3)), (0.5, 0.5, 0.5)))

    frame = rd.render(scene, cam, width=W, height=H, shading=shading)
    assert_finite(frame, "soup")
    tid = frame.triangle_id.astype(np.int64)

    # the reference, cast at the kernel's snapped triangles
    snapped_eye, snapped_xy = snapped_eye_triangles(tris_world, cam, W, H)
    ref_id = cast(snapped_eye, cam, W, H)[0]
    near_edge = (edge_distance_px(snapped_xy, W, H) <= EDGE_EPS).any(axis=0)
    depths = np.sort(per_triangle_depths(snapped_eye, cam, W, H), axis=0)
    second = np.where(np.isfinite(depths[1]), depths[1], np.inf)
    with np.errstate(invalid="ignore"):                           # inf - inf where nothing is hit
        tie = np.isfinite(second) & (second - depths[0] <= TIE_RTOL * depths[0])
    excluded = near_edge | tie
    assert excluded.mean() <= 0.05, f"{100 * excluded.mean():.2f} % of pixels excluded"
    bad = (tid != ref_id) & ~excluded
    print(f"\n[soup n={n} {shading}] covered {100 * np.mean(ref_id >= 0):.1f} %, excluded: {int(near_edge.sum())} "
          f"on edges, {int(tie.sum())} ties; id mismatches elsewhere: {int(bad.sum())}")
    assert not bad.any(), (f"{bad.sum()} pixels differ, e.g. (j, i) {np.argwhere(bad)[:5].tolist()}: kernel "
                           f"{tid[bad][:5].tolist()}, reference {ref_id[bad][:5].tolist()}")

    ref = reference_render(scene, cam, W, H, shading, snap_bits=8)
    same = (tid == ref["triangle_id"]) & (tid >= 0) & ~excluded
    if same.any():
        err = np.max(np.abs(frame.color[same].astype(np.float64) - ref["color"][same]), axis=1)
        print(f"    colour: max err {err.max():.2e} over {int(same.sum())} px")
        assert err.max() <= 1e-3
    bg = (tid < 0) & (ref_id < 0)
    assert np.all(frame.color[bg] == np.float32(0.05))
