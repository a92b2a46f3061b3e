"""The comparison statistics the add-on keeps on the scene, and their text for the panel.

No bpy: ``properties.py`` turns ``RESULT_FIELDS`` into the PropertyGroup ``scene.phong.result``,
the compare operator fills it from ``values_from_comparison`` and the panels show
``panel_rows`` and ``panel_notice``. The numbers are phong_core.compare's, as the batch report
has them: CIEDE2000 over pixels covered in both images and showing the same surface (Blender's
surface-id render against the core's visible polygon, ``compare.same_surface``), visibility
mismatches (covered in both, different surfaces) and coverage mismatches (covered in one)
counted apart, and the figures over every covered pixel kept beside them. Where surfaces cannot
be told apart (Blender before 4.2, or images compared as they are) the ΔE figures are over
every pixel covered in both, and ``panel_notice`` says so.
"""

from __future__ import annotations

# (name, kind, label); kind in 'bool', 'int', 'float', 'string'.
RESULT_FIELDS = (
    ("valid", "bool", "Valid"),
    ("engine", "string", "Engine"),
    ("shading_mode", "string", "Shading"),
    ("width", "int", "Width"),
    ("height", "int", "Height"),
    ("pixels_compared", "int", "Pixels Compared"),
    ("delta_e_mean", "float", "Mean ΔE2000"),
    ("delta_e_p95", "float", "95th Percentile ΔE2000"),
    ("delta_e_p99", "float", "99th Percentile ΔE2000"),
    ("delta_e_max", "float", "Maximum ΔE2000"),
    ("above_jnd", "float", "Above 1 JND"),
    ("delta_e_itp_max", "float", "Maximum ΔE ITP"),
    ("coverage_mismatch", "float", "Coverage Mismatch"),
    ("coverage_mismatch_pixels", "int", "Coverage Mismatch Pixels"),
    ("max_abs_linear", "float", "Maximum Linear Difference"),
    ("heat_scale", "float", "Heat-Map Scale"),
    ("seconds_extract", "float", "Extraction Time"),
    ("seconds_core", "float", "Core Render Time"),
    ("seconds_blender", "float", "Blender Render Time"),
    ("seconds_compare", "float", "Comparison Time"),
    ("seconds_surfaces", "float", "Surface-Id Render Time"),
    ("seconds_start", "float", "Start-Up Time"),
    ("seconds_store", "float", "Image Storing Time"),
    ("seconds_total", "float", "Total Time"),
    ("skipped", "string", "Skipped Objects"),
    # same-surface statistics (Blender 4.2+): which pixels the ΔE figures above cover
    ("same_surface", "bool", "Same-Surface Statistics"),
    ("surface_note", "string", "Why Surfaces Are Not Told Apart"),
    ("visibility_mismatch", "float", "Visibility Mismatch"),
    ("visibility_mismatch_pixels", "int", "Visibility Mismatch Pixels"),
    ("delta_e_mean_all", "float", "Mean ΔE2000, All Covered Pixels"),
    ("delta_e_p99_all", "float", "99th Percentile ΔE2000, All Covered Pixels"),
    ("delta_e_max_all", "float", "Maximum ΔE2000, All Covered Pixels"),
    ("above_jnd_all", "float", "Above 1 JND, All Covered Pixels"),
)

TIMINGS = ("extract", "core", "blender", "compare", "surfaces", "start", "store", "total")


def skipped_text(skipped, limit: int = 3) -> str:
    """[(name, reason), ...] -> '2 skipped: Lamp (not enabled), Text (not a mesh)'."""
    skipped = list(skipped or ())
    if not skipped:
        return ""
    shown = ", ".join(f"{name} ({reason})" for name, reason in skipped[:limit])
    more = f", +{len(skipped) - limit} more" if len(skipped) > limit else ""
    return f"{len(skipped)} skipped: {shown}{more}"


def values_from_comparison(summary: dict, *, engine: str, shading_mode: str, size: tuple[int, int],
                           timings: dict, heat_scale: float, skipped=(), surface_note: str = "") -> dict:
    """Field values from ``Comparison.summary()`` plus the run's context.

    ``summary`` has ``delta_e2000_all`` when the comparison was given which surface each image
    shows (``compare.compare(..., same_surface=...)``); otherwise ``surface_note`` says why not."""
    unknown = set(timings) - set(TIMINGS)
    if unknown:
        raise ValueError(f"unknown timing(s) {sorted(unknown)}; known: {list(TIMINGS)}")
    de = summary["delta_e2000"]
    values = {
        "valid": True, "engine": engine, "shading_mode": shading_mode,
        "width": int(size[0]), "height": int(size[1]),
        "pixels_compared": int(summary["pixels_compared"]),
        "delta_e_mean": de["mean"], "delta_e_p95": de["p95"], "delta_e_p99": de["p99"],
        "delta_e_max": de["max"], "above_jnd": summary["above_jnd"],
        "delta_e_itp_max": summary["delta_e_itp"]["max"],
        "coverage_mismatch": summary["coverage_mismatch"],
        "coverage_mismatch_pixels": int(summary["coverage_mismatch_pixels"]),
        "max_abs_linear": summary["max_abs_linear"], "heat_scale": float(heat_scale),
        "skipped": skipped_text(skipped),
    }
    every = summary.get("delta_e2000_all")
    values["same_surface"] = every is not None
    values["surface_note"] = "" if every is not None else (surface_note or "surfaces not told apart")
    values["visibility_mismatch"] = float(summary.get("visibility_mismatch", 0.0))
    values["visibility_mismatch_pixels"] = int(summary.get("visibility_mismatch_pixels", 0))
    every = every or de  # without surfaces, "all covered pixels" are the compared ones
    values["delta_e_mean_all"], values["delta_e_p99_all"], values["delta_e_max_all"] = (
        float(every["mean"]), float(every["p99"]), float(every["max"]))
    above_all = summary.get("above_jnd_all")
    values["above_jnd_all"] = float(summary["above_jnd"] if above_all is None else above_all)
    for k in TIMINGS:
        values[f"seconds_{k}"] = float(timings.get(k, 0.0))
    return values


def _num(x: float) -> str:
    """Short, precision-preserving: 0.000123 -> '1.23e-04', 0.4567 -> '0.457', 12.3 -> '12.3'."""
    x = float(x)
    if x == 0.0:
        return "0"
    if abs(x) < 0.01:
        return f"{x:.2e}"
    return f"{x:.3g}"


def _getter(v):
    return (lambda k: v[k]) if isinstance(v, dict) else (lambda k: getattr(v, k))


def _pixels(n: int, total: int) -> str:
    return f"{n} px ({100.0 * n / total:.3g} %)" if total else f"{n} px"


def panel_rows(v) -> list[tuple[str, str]]:
    """(label, value) rows for the panels from a mapping (or the PropertyGroup): what was
    compared, its ΔE figures and what was counted apart."""
    get = _getter(v)
    if not get("valid"):
        return []
    total = get("width") * get("height")
    same = get("same_surface")
    rows = [
        ("Engine", f"{get('engine').title()}, {get('shading_mode')}"),
        ("Same surface" if same else "Covered in both", f"{get('pixels_compared')} of {total} px"),
        ("ΔE2000 mean", _num(get("delta_e_mean"))),
        ("ΔE2000 p99", _num(get("delta_e_p99"))),
        ("ΔE2000 max", _num(get("delta_e_max"))),
        ("Above 1 JND", f"{100.0 * get('above_jnd'):.3g} %"),
    ]
    if same:
        rows += [
            ("Other surface", _pixels(get("visibility_mismatch_pixels"), total)),
            ("Max, all covered", f"{_num(get('delta_e_max_all'))} ({100.0 * get('above_jnd_all'):.3g} % > 1)"),
        ]
    rows.append(("Covered in one", f"{get('coverage_mismatch_pixels')} px ({100.0 * get('coverage_mismatch'):.3g} %)"))
    return rows


def detail_rows(v) -> list[tuple[str, str]]:
    """The rest: other percentiles and metrics, the heat map's scale, where the time went."""
    get = _getter(v)
    if not get("valid"):
        return []
    same = get("same_surface")
    return [
        ("ΔE2000 p95", _num(get("delta_e_p95"))),
        ("ΔE ITP max", _num(get("delta_e_itp_max"))),
        ("Max linear diff", _num(get("max_abs_linear"))),
        ("Heat-map scale", f"0 to {_num(get('heat_scale'))} ΔE"),
        ("Core render", f"{get('seconds_core'):.2f} s"),
        ("Blender render", f"{get('seconds_blender'):.2f} s"),
        ("Surface ids", f"{get('seconds_surfaces'):.2f} s" if same else "not rendered"),
        ("Extraction", f"{get('seconds_extract'):.2f} s"),
        ("Comparison", f"{get('seconds_compare'):.2f} s"),
        ("Start-up", f"{get('seconds_start'):.2f} s"),
        ("Storing images", f"{get('seconds_store'):.2f} s"),
        ("Total", f"{get('seconds_total'):.2f} s"),
    ]


def panel_notice(v) -> str:
    """The line above the rows: which pixels the ΔE figures cover."""
    get = _getter(v)
    if not get("valid"):
        return ""
    if get("same_surface"):
        return ("ΔE over pixels showing the same surface in both; other-surface and coverage "
                "mismatches counted apart")
    return f"ΔE over all pixels covered in both: {get('surface_note')}"
