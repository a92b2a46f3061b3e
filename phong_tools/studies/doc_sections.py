"""Generated sections of the documentation: text between ``<!-- NAME:start -->`` and
``<!-- NAME:end -->`` in a markdown file, replaced by the study that produces it
(scripts/robustness.py --write, scripts/convergence.py --write).

Defines ``replace_section``.
"""

from __future__ import annotations

import re
from pathlib import Path

from phong_core.files import write_text


def replace_section(doc: Path, name: str, body: str) -> None:
    """Replace what lies between the markers of section ``name`` in ``doc`` by ``body``
    (the markers stay); the file is rewritten atomically. SystemExit if the markers are missing."""
    text = Path(doc).read_text(encoding="utf-8")
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise SystemExit(f"{doc}: markers {start} ... {end} not found")
    write_text(doc, pattern.sub(lambda _: f"{start}\n{body}\n{end}", text))
