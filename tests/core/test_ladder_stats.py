"""The ladder's statistics (phong_core/ladder.py) on synthetic images, against the comparison
functions called directly: shares as defined (they sum to 1), skipped rungs, the noise test."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from phong_core import ladder as L
from phong_core.compare import compare

CS = "Linear Rec.709"


def _img(value, noise=0.0, seed=0, shape=(12, 16)):
    rng = np.random.default_rng(seed)
    rgb = np.full((*shape, 3), value, dtype=np.float64) + noise * rng.standard_normal((*shape, 3))
    return np.concatenate([np.clip(rgb, 0.0, None), np.ones((*shape, 1))], axis=2).astype(np.float32)


def _chain(values, skip=(), noise=0.01):
    rungs = []
    for k, (spec, v) in enumerate(zip(L.RUNGS, values)):
        if spec.key in skip:
            rungs.append({"key": spec.key, "image": None, "reason": f"{spec.key}: nothing to remove"})
            continue
        core = spec.side == "core"
        rungs.append({"key": spec.key, "image": _img(v, 0 if core else noise, k),
                      "seed1": None if core else _img(v, noise, 100 + k),
                      "alone": _img(v * 0.9, noise, 200 + k) if not core and k else None})
    return rungs


VALUES = [0.5, 0.48, 0.46, 0.40, 0.33, 0.33, 0.25, 0.22, 0.2, 0.24, 0.2, 0.1]


def test_shares_are_the_telescoping_drops_of_the_mean_to_the_file_as_saved():
    rungs = _chain(VALUES)
    stats = L.chain_stats(rungs, CS)
    base = rungs[0]["image"]
    d = [0.0] + [compare(r["image"], base, CS).delta_e2000["mean"] for r in rungs[1:]]
    assert [r["d"] for r in stats["rungs"]] == pytest.approx(d)
    assert stats["total"] == pytest.approx(d[-1])
    shares = [r["share"] for r in stats["rungs"]]
    assert shares[1:] == pytest.approx([(d[k] - d[k - 1]) / d[-1] for k in range(1, len(d))])
    assert sum(shares) == pytest.approx(1.0) and stats["share_sum"] == pytest.approx(1.0)
    assert min(shares) < 0  # core_phong goes back toward the file as saved: a negative share
    # against the previous rung and the noise floor, as the comparison gives them
    k = L.KEYS.index("no_shadows")
    prev = compare(rungs[k]["image"], rungs[k - 1]["image"], CS, metrics=("hyab",))
    assert stats["rungs"][k]["vs_previous"]["delta_e2000"]["p95"] == pytest.approx(prev.delta_e2000["p95"])
    assert stats["rungs"][k]["vs_previous"]["delta_e_hyab"]["mean"] == pytest.approx(prev.delta_e_hyab["mean"])
    floor = compare(rungs[k]["image"], rungs[k]["seed1"], CS).delta_e2000
    assert stats["rungs"][k]["noise_floor"]["max"] == pytest.approx(floor["max"])
    assert stats["rungs"][-1]["noise_floor"]["deterministic"] and stats["rungs"][-1]["noise_floor"]["mean"] == 0.0
    alone = compare(rungs[k]["alone"], base, CS).delta_e2000["mean"]
    assert stats["rungs"][k]["alone_share"] == pytest.approx(alone / d[-1])


def test_a_skipped_rung_keeps_its_reason_repeats_the_previous_image_and_costs_nothing():
    rungs = _chain(VALUES, skip=("no_camera", "point_lights"))
    stats = L.chain_stats(rungs, CS)
    by = {r["key"]: r for r in stats["rungs"]}
    assert by["no_camera"]["status"] == "skipped" and by["no_camera"]["reason"] == "no_camera: nothing to remove"
    assert by["no_camera"]["share"] == 0.0 and by["point_lights"]["share"] == 0.0
    # the rung after a skipped one is compared with the last rung rendered
    k = L.KEYS.index("no_world")
    expect = compare(rungs[k]["image"], rungs[k - 2]["image"], CS).delta_e2000["mean"]
    assert by["no_world"]["vs_previous"]["delta_e2000"]["mean"] == pytest.approx(expect)
    assert sum(r["share"] for r in stats["rungs"]) == pytest.approx(1.0)


def test_a_step_below_the_noise_floor_is_marked_as_such():
    values = list(VALUES)
    values[L.KEYS.index("point_lights")] = values[L.KEYS.index("no_shadows")]  # no change but the noise
    stats = L.chain_stats(_chain(values, noise=0.005), CS)
    by = {r["key"]: r for r in stats["rungs"]}
    assert by["point_lights"]["within_noise"] is True
    assert by["no_shadows"]["within_noise"] is False  # a real step (0.40 -> 0.33) stands out


def test_the_first_rung_is_required():
    with pytest.raises(ValueError, match="first rung"):
        L.chain_stats([{"key": "as_saved", "image": None}], CS)


def test_a_core_rung_the_core_cannot_render_yet_says_why():
    from phong_core.render import RenderSettings  # noqa: PLC0415

    rung = L.BY_KEY["core_shadows"]
    have = {f.name for f in fields(RenderSettings)}
    why = L.core_supports(rung)
    assert (why is None) == ("shadows" in have)
    if why is not None:
        assert "shadows" in why
