"""The pieces a report's self-contained HTML page is built from: escaping, tables, figures,
champion media and the page around them.

Everything a page shows is inside the file: images and videos as ``data:`` URIs, the CSS
in a ``<style>`` element, no script and no font or stylesheet from anywhere else, so the
report opens offline and can be mailed or archived as one file.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import stats
from .sweep_data import RunData, number

MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml",
        ".jpg": "image/jpeg", ".mp4": "video/mp4", ".webm": "video/webm"}

CSS = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 1.5em auto; max-width: 1100px;
       padding: 0 1em; color: #222; background: #fff; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
h3 { font-size: 1.05em; margin-bottom: 0.3em; }
.meta { color: #666; margin-top: 0; }
table { border-collapse: collapse; margin: 0.5em 0; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
table[id^="comparisons"] td:nth-child(2), table[id^="comparisons"] th:nth-child(2) {
  text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
#facts td { text-align: left; } #facts td:first-child { font-weight: 600; }
img, video { max-width: 100%; height: auto; border: 1px solid #ddd; }
.figure img { max-width: 900px; }
.champion { display: flex; flex-wrap: wrap; gap: 12px; align-items: flex-start; }
.champion > * { max-width: 520px; }
.champion > img.diagram { max-width: 100%; flex-basis: 100%; }
.labels span { background: #fde2e2; color: #8a1c1c; border-radius: 3px; padding: 1px 6px;
               margin-right: 4px; }
.clean { color: #2a7a2a; }
.gallery { display: flex; flex-wrap: wrap; gap: 10px; }
.elite { width: 300px; font-size: 13px; } .elite p { margin: 4px 0; }
pre { background: #f6f6f6; border: 1px solid #ddd; padding: 0.6em; overflow: auto;
      max-height: 30em; font-size: 12px; }
"""

#: The page says who wrote it, so a later report may replace it and nothing else.
GENERATOR = '<meta name="generator" content="evobots report">'


def data_uri(path: Path) -> str:
    """``path``'s bytes inline, so the page needs no file beside it."""
    mime = MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def escape(text: object) -> str:
    """``text`` safe inside an element or a quoted attribute."""
    return html.escape(str(text), quote=True)


def html_table(heads: Sequence[str], rows: Iterable[Sequence[str]], table_id: str,
               row_keys: Iterable[str] | None = None) -> str:
    """A table of escaped cells; each row's key (``data-key``) lets a test or a reader find
    it whatever its place, and empty heads give no header row."""
    keys = row_keys if row_keys is not None else itertools.repeat("")
    head = "".join(f"<th>{escape(h)}</th>" for h in heads)
    thead = f"<thead><tr>{head}</tr></thead>" if any(heads) else ""
    body = []
    for key, row in zip(keys, rows, strict=False):
        attr = f' data-key="{escape(key)}"' if key else ""
        body.append(f"<tr{attr}>" + "".join(f"<td>{escape(c)}</td>" for c in row) + "</tr>")
    return (f'<table id="{table_id}">{thead}<tbody>'
            + "".join(body) + "</tbody></table>")


def html_page(title: str, body: list[str]) -> str:
    """The whole page around ``body``: its style sheet inline and the :data:`GENERATOR` tag."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            + GENERATOR +
            f"<title>{escape(title)}</title><style>{CSS}</style></head>\n<body>\n"
            + "\n".join(body) + "\n</body></html>\n")


# ---------------------------------------------------------------------------- figures
@dataclass(frozen=True)
class Curve:
    """One line of the curves figure: a label and its runs' best-so-far per generation."""

    label: str
    runs: tuple[Sequence[float] | np.ndarray, ...]


def curves_svg(curves: Sequence[Curve], title: str = "") -> str:
    """Mean best-so-far fitness per generation of each curve, with its 95% t band."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator

    fig = Figure(figsize=(8, 4.5), dpi=100)
    ax = fig.subplots()
    colours = itertools.cycle(["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                               "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"])
    drawn = 0
    for curve, colour in zip(curves, colours, strict=False):
        runs = stats.pad_curves(curve.runs)
        if runs.size == 0:
            continue
        mean, lo, hi = stats.mean_band(runs)
        gens = range(runs.shape[1])
        ax.plot(gens, mean, color=colour, lw=1.5, label=f"{curve.label} (n={runs.shape[0]})")
        ax.fill_between(gens, lo, hi, color=colour, alpha=0.18, lw=0)
        drawn += 1
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("best fitness so far (mean, 95% CI)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.25)
    if drawn:
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    return buf.getvalue()


def svg_img(svg: str, alt: str) -> str:
    """An SVG figure as an inline image (the page's one curves figure)."""
    uri = "data:image/svg+xml;base64," + base64.b64encode(svg.encode()).decode("ascii")
    return f'<div class="figure"><img id="curves" src="{uri}" alt="{escape(alt)}"></div>'


# ---------------------------------------------------------------------------- champions
def _labels(run: RunData) -> str:
    if not run.finished or run.labels is None:
        return ""
    if not run.labels:
        return '<p class="labels clean">no cheat labels</p>'
    return ('<p class="labels">cheat labels: '
            + "".join(f"<span>{escape(x)}</span>" for x in run.labels) + "</p>")


def champion_html(run: RunData) -> str:
    """The still, video and CGP diagram the run directory has, and its labels."""
    m = run.media
    parts = []
    if m.still:
        parts.append(f'<img class="still" src="{data_uri(m.still)}" '
                     f'alt="{escape(run.name)}: champion still">')
    if m.video and m.video.suffix == ".gif":
        parts.append(f'<img class="video" src="{data_uri(m.video)}" '
                     f'alt="{escape(run.name)}: champion animation">')
    elif m.video:
        parts.append(f'<video controls muted preload="auto" src="{data_uri(m.video)}">'
                     "</video>")
    if m.diagram:
        parts.append(f'<img class="diagram" src="{data_uri(m.diagram)}" '
                     f'alt="{escape(run.name)}: CGP graph">')
    media = f'<div class="champion">{"".join(parts)}</div>' if parts else ""
    return _labels(run) + media


def robustness_html(run: RunData) -> list[str]:
    """``evobots robustness``'s answer: each engine's nominal fitness, the perturbed
    robots' median, 10th percentile and worst, the transfer score, and the histogram."""
    m = run.media
    if not m.transfer and m.robustness is None:
        return []
    out = ["<h2>Robustness to the reality gap</h2>"]
    if m.transfer:
        out.append(html_table(
            ["Engine", "Nominal", "Median", "10th percentile", "Worst", "Transfer"],
            [(r["engine"], number(r["nominal"], 4), number(r["median"], 4),
              number(r["p10"], 4), number(r["worst"], 4), number(r["transfer"], 3))
             for r in m.transfer], "transfer", (r["engine"] for r in m.transfer)))
    if m.robustness is not None:
        out.append(f'<div class="figure"><img src="{data_uri(m.robustness)}" '
                   'alt="fitness across the reality gap"></div>')
    return out


def map_html(run: RunData) -> list[str]:
    """A QD run's map: its size and labelled share (in red when labels are many), the
    picture, a gallery of elites (still or video, fitness, measures, labels) and a damage
    recovery's plot."""
    m = run.media.map
    if m is None:
        return []
    share = m.labelled / m.elites if m.elites else 0.0
    warn = ' class="labels"' if share >= 0.25 else ' class="labels clean"'
    out = ["<h2>Map of elites</h2>",
           f"<p>{m.elites} elites in {m.cells} cells ({100 * m.elites / max(m.cells, 1):.1f}%), "
           f"measures {escape(', '.join(m.measure_names))}</p>",
           f"<p{warn}>{m.labelled} of {m.elites} elites carry labels "
           f"({100 * share:.0f}%)</p>"]
    if m.picture:
        out.append(f'<div class="figure"><img id="archive" src="{data_uri(m.picture)}" '
                   'alt="map of elites"></div>')
    if m.gallery:
        cards = []
        for e in m.gallery:
            shown = e.video or e.still
            media = ("" if shown is None else
                     f'<video controls muted preload="auto" src="{data_uri(shown)}"></video>'
                     if shown.suffix == ".mp4" else
                     f'<img class="still" src="{data_uri(shown)}" alt="elite {e.number}">')
            tags = ("".join(f"<span>{escape(x)}</span>" for x in e.labels)
                    if e.labels else "no labels")
            measures = ", ".join(f"{v:.3g}" for v in e.measures)
            cards.append(f'<div class="elite">{media}<p>elite {e.number}: fitness '
                         f'{e.fitness:.4g}<br>measures ({escape(measures)})</p>'
                         f'<p class="labels{" clean" if not e.labels else ""}">{tags}</p>'
                         "</div>")
        out += ["<h3>Gallery</h3>", f'<div class="gallery">{"".join(cards)}</div>']
    if m.adapt_plot:
        out += ["<h3>Damage recovery</h3>",
                f'<div class="figure"><img id="adapt" src="{data_uri(m.adapt_plot)}" '
                'alt="damage recovery trials"></div>']
    return out
