"""``report.html``: a finished results folder as one self-contained page a browser opens from disk.

:func:`write_html_report` reads a results folder (``results.json``, ``report.md``, the PNG figures,
the model file when there is one) and writes ``report.html`` beside them: the report's text and
tables, every figure embedded as a base64 ``data:`` URI (no other file is needed, no server, no
network), the warnings of the run in a section of their own, the model file's text and the full
``results.json`` (folded).

``report.md`` is converted by :func:`markdown_to_html` (markdown-it-py: CommonMark and pipe tables);
its own ``## Warnings`` section gives way to the page's warnings box under the title.
"""

from __future__ import annotations

import base64
import html
import json
import re
from pathlib import Path

from acoustics_casadi.presentation.errors import PresentationError

__all__ = ["write_html_report", "render_html_report", "markdown_to_html"]

_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
_MODEL_NAMES = ("model.toml",)

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; color: #1a1a1a;
       max-width: 1100px; margin: 0 auto; padding: 1.5rem 2rem 4rem; line-height: 1.45; background: #fff; }
h1 { font-size: 1.7rem; border-bottom: 3px solid #1f77b4; padding-bottom: .3rem; }
h2 { font-size: 1.3rem; margin-top: 2.2rem; border-bottom: 1px solid #ccd; padding-bottom: .2rem; }
h3 { font-size: 1.05rem; margin-top: 1.6rem; }
table { border-collapse: collapse; margin: .8rem 0; font-size: .86rem; display: block; overflow-x: auto; }
th, td { border: 1px solid #c8cdd6; padding: .3rem .55rem; text-align: right; white-space: nowrap; }
th { background: #e8eef7; text-align: center; white-space: normal; min-width: 3.5rem; }
td:first-child, th:first-child { text-align: left; }
tr:nth-child(even) td { background: #f6f8fb; }
img { max-width: 100%; height: auto; border: 1px solid #e0e0e0; margin: .4rem 0 1rem; }
code { background: #f0f2f5; padding: 0 .25rem; border-radius: 3px; font-size: .9em; }
pre { background: #f6f8fa; border: 1px solid #dde; padding: .8rem 1rem; overflow-x: auto; font-size: .82rem;
      line-height: 1.35; }
.warnings { background: #fff6e0; border: 1px solid #e0a800; border-left: 6px solid #e0a800;
            padding: .6rem 1.2rem; margin: 1rem 0; }
.warnings h2 { border: none; margin-top: .3rem; color: #7a5200; }
.nowarn { color: #2b7a2b; }
.meta { color: #555; font-size: .85rem; }
details summary { cursor: pointer; font-weight: 600; margin: .6rem 0; }
figure { margin: 1rem 0 1.6rem; }
figcaption { font-size: .9rem; color: #333; }
"""


# ----------------------------------------------------------------------------- markdown
def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def markdown_to_html(text: str, images: dict | None = None) -> str:
    """Convert Markdown (``report.md``) to HTML with markdown-it-py (CommonMark and tables).

    Parameters
    ----------
    text : str
        CommonMark with GitHub's pipe tables (a ``|`` inside a cell written ``\\|``); raw HTML
        in the text is escaped, not passed through.
    images : dict, optional
        ``src -> URI`` replacing image sources (the embedded figures).

    Returns
    -------
    str
        HTML (block elements, no ``<html>`` wrapper); every heading carries an ``id`` made from
        its text (``"Largest increase"`` -> ``largest-increase``).
    """
    from markdown_it import MarkdownIt

    images = images or {}
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    for k, tok in enumerate(tokens):
        if tok.type == "heading_open" and k + 1 < len(tokens):
            tok.attrSet("id", _anchor(tokens[k + 1].content))
        for child in tok.children or ():
            if child.type == "image" and child.attrGet("src") in images:
                child.attrSet("src", images[child.attrGet("src")])
    return md.renderer.render(tokens, md.options, {})


def _without_section(text: str, title: str) -> str:
    """``text`` without its level-2 section ``title`` (up to the next level-2 heading)."""
    return re.sub(rf"(?ms)^## {re.escape(title)}[ \t]*\n.*?(?=^## |\Z)", "", text)


def _final_name(folder: Path) -> str:
    """The results folder's own name, also while it is written as ``.<name>.partial-XXXX``."""
    m = re.fullmatch(r"\.(.+)\.partial-[^/]*", folder.name)
    return m.group(1) if m else folder.name


# ----------------------------------------------------------------------------- the page
def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _warning_items(warnings) -> list:
    items = []
    for w in warnings or []:
        if isinstance(w, dict):
            kind = w.get("category") or w.get("kind") or w.get("type") or ""
            msg = w.get("message") or w.get("text") or json.dumps(w, ensure_ascii=False)
            items.append((str(kind), str(msg)))
        else:
            items.append(("", str(w)))
    return items


def _model_file(folder: Path, results: dict):
    for name in _MODEL_NAMES:
        if (folder / name).is_file():
            return folder / name
    given = results.get("model_file")
    if given:
        p = Path(given)
        for cand in (p, folder / p.name):
            if cand.is_file() and cand.suffix == ".toml":
                return cand
    return None


def _summary_table(results: dict) -> str:
    """The controllers of results.json as a table (used when there is no report.md)."""
    cols = (("name", "name", None), ("kind", "kind", None), ("α", "alpha", "g"), ("γ", "gamma", ".4g"),
            ("stable with truth", "stable_with_truth", None),
            ("mode-1 reduction (dB)", "reduction_db_at_mode1", ".2f"),
            ("max increase, residual band (dB)", "max_increase_db_residual", "+.2f"),
            ("decay time 60 dB (s)", "decay_time_60db_s", ".3f"))

    def fmt(v, spec):
        if v is None:
            return "–"
        if isinstance(v, bool):
            return "yes" if v else "<strong>no</strong>"
        return format(v, spec) if spec and isinstance(v, (int, float)) else html.escape(str(v))

    head = "".join(f"<th>{html.escape(c[0])}</th>" for c in cols)
    rows = "".join("<tr>" + "".join(f"<td>{fmt(c.get(k), spec)}</td>" for _, k, spec in cols) + "</tr>"
                   for c in results.get("controllers", []))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"


def render_html_report(out_dir) -> str:
    """The HTML text of the report of the results folder ``out_dir`` (see :func:`write_html_report`).

    Parameters
    ----------
    out_dir : str or Path
        A finished results folder (with ``results.json``).

    Returns
    -------
    str
        A complete, self-contained HTML document.
    """
    folder = Path(out_dir)
    rpath = folder / "results.json"
    if not rpath.is_file():
        raise PresentationError(f"{str(folder)!r} is not a results folder: it has no results.json "
                              f"(make one with `acoustics-casadi run MODEL.toml --out {folder}`)")
    try:
        results = json.loads(rpath.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PresentationError(f"cannot read {str(rpath)!r}: {exc}") from exc
    figures = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".png",) and p.is_file())
    images = {p.name: _data_uri(p) for p in figures}
    name = str(results.get("model") or _final_name(folder))

    parts = []
    warn = _warnings_html(results)
    md = folder / "report.md"
    used = set()
    if md.is_file():
        text = md.read_text(encoding="utf-8")
        used = {m.group(1) for m in re.finditer(r"!\[[^\]]*\]\(([^)\s]+)\)", text)}
        report = markdown_to_html(_without_section(text, "Warnings"), images)
        head, sep, tail = report.partition("</h1>")        # the warnings right under the title
        parts.append(head + sep + "\n" + warn + tail if sep else warn + report)
    else:
        parts.append(f"<h1>{html.escape(name)}</h1>")
        parts.append(warn)
        if results.get("description"):
            parts.append(f"<p>{html.escape(str(results['description']))}</p>")
        parts.append("<h2>Controllers closed with the truth model</h2>" + _summary_table(results))
    rest = [p for p in figures if p.name not in used]
    if rest:
        parts.append("<h2>Figures</h2>" if not used else "<h2>More figures</h2>")
        for p in rest:
            cap = html.escape(p.stem.replace("_", " "))
            parts.append(f'<figure id="fig-{html.escape(p.stem)}"><img alt="{cap}" src="{images[p.name]}">'
                         f"<figcaption>{cap} (<code>{html.escape(p.name)}</code>)</figcaption></figure>")
    parts += _appendix(folder, results)
    body = "\n".join(parts)
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{html.escape(name)}: acoustics_casadi report</title>\n<style>{_CSS}</style>\n"
            f"</head>\n<body>\n{body}\n</body>\n</html>\n")


def _warnings_html(results: dict) -> str:
    """The run's warnings as a section (or a line saying there were none)."""
    warnings = _warning_items(results.get("warnings"))
    if not warnings:
        return '<p class="nowarn" id="warnings">The run gave no warnings.</p>'
    lis = "".join(f"<li>{'<strong>' + html.escape(k) + '</strong>: ' if k else ''}{html.escape(m)}</li>"
                  for k, m in warnings)
    return (f'<section class="warnings" id="warnings"><h2>Warnings ({len(warnings)})</h2>'
            f"<ul>{lis}</ul></section>")


def _appendix(folder: Path, results: dict) -> list:
    """The report's end: the model file, the full results.json and who wrote it (HTML parts)."""
    parts = []
    model = _model_file(folder, results)
    parts.append('<h2 id="model-file">Model file</h2>')
    if model is not None:
        parts.append(f'<p class="meta"><code>{html.escape(str(model.name))}</code></p>'
                     f"<pre>{html.escape(model.read_text(encoding='utf-8'))}</pre>")
    else:
        parts.append("<p>The model file is not in the results folder.</p>")
    parts.append('<h2 id="results-json">results.json</h2><details><summary>show the full '
                 'results.json</summary><pre>'
                 + html.escape(json.dumps(results, indent=2, ensure_ascii=False)) + "</pre></details>")
    version = results.get("acoustics_casadi_version")
    parts.append(f'<p class="meta">Written by acoustics_casadi{" " + html.escape(str(version)) if version else ""} '
                 f"from <code>{html.escape(_final_name(folder))}</code>; every figure is embedded in this file.</p>")
    return parts


def write_html_report(out_dir, filename: str = "report.html") -> Path:
    """Write ``report.html`` into a finished results folder.

    Parameters
    ----------
    out_dir : str or Path
        The results folder (``results.json``, ``report.md``, the PNG figures, ``model.toml`` or
        the model file named in ``results.json``).
    filename : str
        Name of the page inside ``out_dir``.

    Returns
    -------
    Path
        The page written.

    Raises
    ------
    PresentationError
        ``out_dir`` has no readable ``results.json``.
    """
    text = render_html_report(out_dir)
    path = Path(out_dir) / filename
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
