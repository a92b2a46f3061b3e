"""The comparison's cost: phong_core.compare.compare on one image pair, colour-science (the
reference, backend numpy) against the compiled loop (backend numba, phong_core/jit/metrics.py),
at the batch's default size and at 1080p, in one run (ratios in the same run: the machine is
shared), and the largest difference of any per-pixel value between the two; and FLIP (the native
runs' metric for large differences): NVIDIA's flip_evaluator (the reference) against the compiled
FLIP of phong_core/jit/flip.py, for a new pair and for a pair whose reference image was filtered
before (the batch compares Blender's native image with six core images).

    python -m phong_tools.bench.metrics [--runs 5] [--publish]

``--publish`` writes the table into docs/benchmarks.md between the markers
<!-- metrics-bench:start --> and <!-- metrics-bench:end -->.
"""

from __future__ import annotations

import argparse

import numpy as np

from phong_core import compare

from .common import ROOT, cpu_pressure, median_seconds

SIZES = ((320, 180), (1920, 1080))


def pair(width: int, height: int, seed: int = 1):
    """Two renders' worth of pixels: values up to 1.5 (above white, as renders have), the second
    the first with noise, every pixel covered."""
    rng = np.random.default_rng(seed)
    a = np.concatenate([rng.random((height, width, 3)) * 1.5, np.ones((height, width, 1))], axis=2)
    b = np.clip(a + rng.normal(0.0, 0.05, a.shape), 0.0, None)
    b[..., 3] = 1.0
    return a, b


def measure(runs: int) -> str:
    lines = [f"**Comparison** (compare() on one image pair, CIEDE2000 + HyAB + ΔE ITP + OpenImageIO's compare; "
             f"median of {runs}; {cpu_pressure() or 'load not known'})", "",
             "| image | colour-science (numpy) | compiled (numba) | numpy / numba | largest difference, ΔE2000 / ΔE ITP |",
             "|---|---|---|---|---|"]
    for w, h in SIZES:
        a, b = pair(w, h)
        t_ref = median_seconds(lambda: compare.compare(a, b, metrics=("hyab",), backend="numpy"), runs)
        t_jit = median_seconds(lambda: compare.compare(a, b, metrics=("hyab",), backend="numba"), runs)
        ref = compare.pixel_differences(a[..., :3], b[..., :3], backend="numpy")
        got = compare.pixel_differences(a[..., :3], b[..., :3], backend="numba")
        d2000, ditp = (float(np.abs(g - r).max()) for g, r in ((got[0], ref[0]), (got[2], ref[2])))
        lines.append(f"| {w}x{h} | {t_ref:.3f} s | {t_jit:.3f} s | {t_ref / t_jit:.1f}x | {d2000:.1e} / {ditp:.1e} |")
    lines += ["", f"**FLIP** (compare.flip_map on one image pair; median of {runs})", "",
              "| image | flip_evaluator | compiled, new pair | compiled, reference filtered before | "
              "flip_evaluator / compiled (new, known reference) | largest difference |",
              "|---|---|---|---|---|---|"]
    for w, h in SIZES:
        a, b = pair(w, h)
        t_ref = median_seconds(lambda: compare.flip_map(a, b, backend="numpy"), runs)
        k = [0]

        def fresh():  # both images new to the cache: another noise pattern every call
            k[0] += 1
            rng = np.random.default_rng(1000 + k[0])
            x = a.copy()
            x[..., :3] = rng.random((h, w, 3))
            compare.flip_map(x, b, backend="numba")

        t_new = median_seconds(fresh, runs)

        def known():  # the reference cached, the test image new
            k[0] += 1
            y = b.copy()
            y[0, 0, 0] = 0.001 * k[0]
            compare.flip_map(a, y, backend="numba")

        t_known = median_seconds(known, runs)
        diff = float(np.abs(compare.flip_map(a, b, backend="numba") - compare.flip_map(a, b, backend="numpy")).max())
        lines.append(f"| {w}x{h} | {t_ref:.3f} s | {t_new:.3f} s | {t_known:.3f} s | "
                     f"{t_ref / t_new:.1f}x, {t_ref / t_known:.1f}x | {diff:.1e} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m phong_tools.bench.metrics", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--publish", action="store_true", help="write the table into docs/benchmarks.md")
    args = ap.parse_args(argv)
    md = measure(max(1, args.runs))
    print(md)
    if args.publish:
        from phong_tools.studies.doc_sections import replace_section  # noqa: PLC0415

        replace_section(ROOT / "docs" / "benchmarks.md", "metrics-bench", md)
        print("published the comparison table to docs/benchmarks.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
