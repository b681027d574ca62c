"""The roofline's counting and formulas (bench/roofline.py) on tiny cases: nothing is timed.

The measured figures are in bench/results/roofline.md (`python bench/roofline.py`).
"""
import math

import numpy as np
import pytest

import roofline as rl

CENSUS_KEYS = {cost.per for cost in rl.COSTS}


def tiny_census(k=1):
    """k of every item a cost is counted per."""
    return {key: k for key in CENSUS_KEYS}


def test_every_cost_is_positive_and_in_a_stage():
    for cost in rl.COSTS:
        assert cost.stage in rl.STAGES
        assert min(cost.work) >= 0 and sum(cost.work) > 0
        assert cost.what


def test_every_stage_moves_bytes_and_all_but_the_frame_write_compute():
    work = rl.stage_work(tiny_census())
    for stage in rl.STAGES:
        assert work[stage].memory + work[stage].cache > 0
        assert work[stage].flops > 0


def test_trilinear_level_reads_four_rgb_float32_texels():
    (level,) = [c for c in rl.COSTS if c.stage == "texel fetch" and c.per == "levels"]
    assert level.work.cache == 4 * 12 + 3 * 8  # 4 texels of 12 B, the level's row of 3 int64


def test_stage_work_is_the_census_times_the_costs():
    one = rl.stage_work(tiny_census(1))
    three = rl.stage_work(tiny_census(3))
    for stage in rl.STAGES:
        assert three[stage] == pytest.approx(tuple(3 * v for v in one[stage]))
    census = dict(tiny_census(0), covered=2)
    work = rl.stage_work(census)
    expected = sum((c.work.flops * 2 for c in rl.COSTS
                    if c.stage == "lighting" and c.per == "covered"))
    assert work["lighting"].flops == expected


def test_frame_work_sums_the_stages():
    work = rl.stage_work(tiny_census(2))
    total = rl.frame_work(work)
    assert total.flops == sum(w.flops for w in work.values())
    assert total.memory == sum(w.memory for w in work.values())


def test_limit_is_the_largest_of_bytes_over_bandwidth_and_flops_over_peak():
    rates = {"memory": 10e9, "cache": 100e9, "flops": 50e9}
    w = rl.Work(memory=1e9, cache=0, flops=1e9)  # 0.1 s of memory, 0.02 s of flops
    assert rl.limit_seconds(w, rates) == pytest.approx(max(1e9 / 10e9, 1e9 / 50e9))
    assert rl.binding(w, rates) == "memory"
    w = rl.Work(memory=1e6, cache=1e9, flops=1e11)
    assert rl.limit_seconds(w, rates) == pytest.approx(1e11 / 50e9)
    assert rl.binding(w, rates) == "flops"
    w = rl.Work(cache=1e11)
    assert rl.limit_seconds(w, rates) == pytest.approx(1.0)
    assert rl.binding(w, rates) == "cache"


def test_gap_is_measured_over_limit():
    assert rl.gap(0.03, 0.001) == pytest.approx(30.0)
    assert rl.gap(0.01, 0.0) == math.inf


def test_limits_use_the_better_stream_figure_and_the_float64_peak():
    machine = {"copy": {"1": 30.0, "2": 40.0}, "triad": {"1": 20.0, "2": 45.0},
               "cache_copy": {"1": 200.0, "2": 390.0}, "fma_f64": {"1": 45.0, "2": 90.0},
               "fma_f32": {"1": 90.0, "2": 180.0}}
    rates = rl.limits_of(machine, 2)
    assert rates == {"memory": 45e9, "cache": 390e9, "flops": 90e9}
    best = rl.best_machine([dict(machine, registers={}), dict(
        machine, copy={"1": 31.0, "2": 39.0}, registers={})])
    assert best["copy"] == {"1": 31.0, "2": 40.0}


def test_runs_follow_the_gathers_chunks():
    seen = np.array([[-1, 3, 3, 3, 4, 4, -1, 5],
                     [2, 2, 2, 2, 2, 2, 2, 2]], np.int32)
    # Row 0: runs 3, 4, 5; with 4-pixel chunks the 3-run does not cross x = 4 but the 2-run of
    # row 1 is cut there.
    assert rl.runs_of(seen, 128) == 3 + 1
    assert rl.runs_of(seen, 4) == 3 + 2


def fake_results():
    stage = {"work": rl.Work(1.0, 2.0, 3.0)._asdict(), "limit_s": 0.0005, "binding": "flops",
             "measured_s": 0.0123, "spread_s": 0.0001, "gap": 24.6}
    scene = {"label": "tiny", "stages": {s: dict(stage) for s in rl.STAGES},
             "frame": {"measured_s": 0.05, "limit_s": 0.002, "gap": 25.0}}
    return {"meta": {"threads": 2, "date": "2000-01-01", "disturbed": False},
            "rates": {"memory": 40e9, "cache": 300e9, "flops": 80e9},
            "scenes": {"a": scene, "b": scene}}


def test_readme_block_quotes_the_results(tmp_path):
    block = rl.readme_block(fake_results())
    assert block.startswith(rl.README_START) and block.endswith(rl.README_END)
    for stage in rl.STAGES:
        assert f"| {stage} | 12.3 / 0.50 ms | 24.6x | 12.3 / 0.50 ms | 24.6x |" in block
    assert "| whole frame | 50.0 / 2.00 ms | **25.0x** | 50.0 / 2.00 ms | **25.0x** |" in block
    assert "40.0 GB/s" in block and "80 GFLOP/s" in block

    readme = tmp_path / "README.md"
    readme.write_text(f"## Speed\n\ntext\n\n{rl.README_START}\nold\n{rl.README_END}\n\n## Next\n")
    assert rl.update_readme(fake_results(), readme)
    text = readme.read_text()
    assert "old" not in text and text.startswith("## Speed\n\ntext\n\n")
    assert text.endswith(f"{rl.README_END}\n\n## Next\n") and "24.6x" in text
    readme.write_text("no markers\n")
    assert not rl.update_readme(fake_results(), readme)
    assert readme.read_text() == "no markers\n"
