"""The report's time summary names the largest share of the time split (report.largest_share),
in the terminal summary and on the report page."""

from __future__ import annotations

import random

from phong_tools.batch import html as html_mod
from phong_tools.batch import jobs, report


def _split(seed: int) -> dict:
    rng = random.Random(seed)
    return {k: round(rng.uniform(0.0, 100.0), 3) for k in jobs.SPLIT}


def test_largest_share_is_the_biggest_part_and_its_fraction():
    for seed in range(20):
        split = _split(seed)
        part, seconds, frac = report.largest_share(split)
        # independently: sort the parts, the first is the largest; its fraction of the sum
        ranked = sorted(split.items(), key=lambda kv: -kv[1])
        assert (part, seconds) == ranked[0]
        assert abs(frac - ranked[0][1] / sum(split.values())) < 1e-12
    assert report.largest_share(dict.fromkeys(jobs.SPLIT, 0.0)) is None
    assert report.largest_share({}) is None


def test_summary_and_page_name_the_largest_share(tmp_path):
    split = dict.fromkeys(jobs.SPLIT, 1.0)
    split["comparison"] = 7.0  # 7 of 15: 47 %
    doc = {"scenes": [], "time_split": split, "seconds": 12.0}
    text = report.summary(doc, tmp_path)
    assert "largest share: comparison, 7.0 s (47% of the time summed over files)" in text
    page = html_mod._split_table(split, 12.0)
    assert "Largest share: <b>comparison</b>, 7.0 s (47%" in page
    assert '<tr class="largest"><th>comparison</th>' in page
    assert page.count('class="largest"') == 1
    assert "largest share" not in report.summary({"scenes": [], "time_split": {}, "seconds": 0.0}, tmp_path)
