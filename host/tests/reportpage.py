"""Reading an ``imulog report`` page back, for the tests (host/tests and the end-to-end tests).

:class:`Page` parses the HTML with :mod:`html.parser`; :func:`check_terms` compares its table
of noise terms with an ``analyze`` document through conversion factors written out by hand
here (not :mod:`imulog.units`), so a wrong conversion in the package fails the comparison.
"""

from __future__ import annotations

import base64
import math
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

G0 = 9.80665  # m/s² per g (standard gravity)
DEG = 180.0 / math.pi

#: Hand-written factors from the JSON's U-based value to the page's headline unit.
HEADLINE = {
    "rad/s": {"Q": (DEG, "deg"), "N": (DEG * 60.0, "deg/√h"), "B": (DEG * 3600.0, "deg/h"),
              "K": (DEG * 3600.0 * 60.0, "deg/h/√h"), "R": (DEG * 3600.0 * 3600.0, "deg/h²")},
    "m/s^2": {"Q": (1.0, "m/s"), "N": (60.0, "m/s/√h"), "B": (1e6 / G0, "µg"),
              "K": (3600.0 * 60.0, "m/s/h^1.5"), "R": (3600.0 * 1e6 / G0, "µg/h")},
}

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """What a test needs from the page: tags, figures, text, and the tables' rows.

    ``rows``: each ``<tr>`` with ``data-*`` attributes, as a dict of those attributes, each
    classed cell's text under its class (``value``, ``ci68``, ...) and every cell's text in
    order under ``cells``.
    """

    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str | None]]] = []
        self.figures: dict[str, dict[str, str | None]] = {}
        self.rows: list[dict[str, Any]] = []
        self.text: list[str] = []
        self._fig: str | None = None
        self._row: dict[str, Any] | None = None
        self._cell: str | None = None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append((tag, a))
        if tag == "figure":
            self._fig = a["id"]
            self.figures[self._fig] = {"file": a.get("data-file")}
        elif tag == "img" and self._fig is not None:
            self.figures[self._fig]["src"] = a.get("src")
        elif tag == "tr" and any(k.startswith("data-") for k in a):
            self._row = {k: v or "" for k, v in a.items()}
            self._row["cells"] = []
        elif tag == "td" and self._row is not None:
            self._cell = (a.get("class") or "").replace("num", "").strip() or "-"
            self._row[self._cell] = ""
            self._row["cells"].append("")

    def handle_endtag(self, tag):
        if tag == "figure":
            self._fig = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None
        elif tag == "td":
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._row is not None and self._cell:
            self._row[self._cell] += data
            self._row["cells"][-1] += data

    def labelled(self) -> dict[str, list[str]]:
        """The summary and timing tables: row label (``data-row``) → the cells per sensor."""
        return {r["data-row"]: r["cells"] for r in self.rows if "data-row" in r}


def close(shown: str, expect: float) -> bool:
    """``shown`` (4 significant digits) is ``expect`` to the printed precision."""
    half = 0.5 * 10.0 ** (math.floor(math.log10(abs(expect))) - 3)
    return abs(float(shown) - expect) <= half * (1 + 1e-9)


def check_figures(page: Page, folder: Path) -> None:
    """Every figure is an ``<img>`` with a PNG data URI equal to the PNG file beside the page,
    and the folder holds no other PNG."""
    assert sorted(p.name for p in folder.glob("*.png")) == \
        sorted(f["file"] for f in page.figures.values())
    for f in page.figures.values():
        src = f["src"]
        assert src.startswith("data:image/png;base64,")
        png = base64.b64decode(src.split(",", 1)[1], validate=True)
        assert png[:8] == PNG_MAGIC
        assert png == (folder / f["file"]).read_bytes()


def check_offline(page: Page) -> None:
    """No script, style sheet link or frame; every src/href is a data URI or an anchor."""
    names = {t for t, _ in page.tags}
    assert not names & {"script", "link", "iframe", "object", "embed"}
    for _, a in page.tags:
        for k in ("src", "href"):
            if a.get(k) is not None:
                assert a[k].startswith(("data:", "#")), a[k]


def check_terms(page: Page, an: dict[str, Any]) -> int:
    """The page's terms table equals ``an`` (an ``analyze --json`` document) to the printed
    precision, row by row; returns how many terms were identified."""
    rows = {(r["data-sensor-id"], r["data-axis"], r["data-term"]): r for r in page.rows
            if "data-term" in r and r["data-term"] != "GM"}
    assert len(rows) == 5 * len(an["axes"])
    identified = 0
    for a in an["axes"]:
        for k, t in a["terms"].items():
            row = rows[(str(a["sensor_id"]), a["name"], k)]
            f, unit = HEADLINE[a["unit"]][k]
            assert row["unit"] == unit
            if not t["identified"]:
                assert row["value"] == "–" and row["status"].startswith("not identified: ")
                continue
            identified += 1
            assert close(row["value"], t["value"] * f), (a["sensor"], a["name"], k)
            for level in ("ci68", "ci95"):
                lo, hi = row[level].strip("[]").split(", ")
                assert close(lo, t[level][0] * f)
                assert hi == "unbounded" if t[level][1] is None else close(hi, t[level][1] * f)
    return identified
