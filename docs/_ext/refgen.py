"""The model-file and results-file references, generated from the code, and the tutorial's images.

``python scripts/make_references.py`` writes (both are committed, so they read on GitHub too):

``docs/reference/model-file.md``
    Every key of every table of a model file: type and unit, default, description and allowed
    values, one section per table (``acoustics_casadi.config.reference_rows()``).
``docs/reference/results-file.md``
    The typed results of a run (``acoustics_casadi.persistence.results``: ``RunResult``,
    ``ControllerResult`` and the dataclasses they hold), one table of fields per dataclass
    (:func:`dataclass_reference_markdown`).

``python scripts/make_references.py --images`` also draws the tutorial's figures into
``docs/images/`` (:func:`tutorial_images`). As a Sphinx extension it warns (an error under
``-W``) when a committed page is not what the code generates now; tests/test_docs_reference.py
fails then too. These functions are plain Python (no Sphinx) so tests can call them.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
import typing
from pathlib import Path

__all__ = ["model_file_markdown", "results_file_markdown", "dataclass_reference_markdown",
           "PAGES", "stale_pages", "write_pages", "tutorial_images", "setup"]

_HEADER = ("<!-- generated from the code by `python scripts/make_references.py` (docs/_ext/refgen.py): "
           "do not edit, edit the code and regenerate -->\n\n")


# ----------------------------------------------------------------------------- dataclasses
def _docstring_fields(cls) -> dict:
    """``name -> text`` from the ``Attributes``/``Parameters`` sections of a numpydoc docstring."""
    doc = (cls.__doc__ or "").expandtabs()
    lines = doc.splitlines()
    out, cur, in_sec = {}, None, False
    indent = None
    for i, line in enumerate(lines):
        s = line.strip()
        nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if s in ("Attributes", "Parameters") and set(nxt) == {"-"}:
            in_sec, cur, indent = True, None, None
            continue
        if in_sec and s and set(s) == {"-"}:
            continue
        if in_sec and s and nxt and set(nxt) == {"-"}:          # next section starts
            in_sec = False
            continue
        if not in_sec:
            continue
        lead = len(line) - len(line.lstrip())
        if s and (indent is None or lead <= indent):
            indent = lead
            names = s.split(":")[0]
            cur = [n.strip() for n in names.split(",")]
            for n in cur:
                out.setdefault(n, "")
            for n in cur:                          # the type after ":" is the table's type column
                out[n] = ""
        elif s and cur:
            for n in cur:
                out[n] = (out[n] + " " + s).strip()
    return out


def _type_name(tp) -> str:
    """A type as a reader writes it: ``float or None``, ``list of ControllerResult``,
    ``dict of str to float``, ``Signals`` (not ``<class 'Signals'>`` or ``Optional[float]``)."""
    if isinstance(tp, str):                                   # an unresolved annotation's text
        text = re.sub(r"\b(typing|acoustics_casadi(\.\w+)*|numpy|np)\.", "", tp)
        return re.sub(r"\s*\|\s*", " or ", text.replace("NoneType", "None"))
    if tp is type(None):
        return "None"
    if tp is typing.Any:
        return "any"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        rest = [a for a in args if a is not type(None)]
        return " or ".join([_type_name(a) for a in rest] + (["None"] if len(rest) < len(args) else []))
    if origin in (list, set, frozenset) and args:
        return f"{origin.__name__} of {_type_name(args[0])}"
    if origin is tuple and args:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"tuple of {_type_name(args[0])}"
        return "tuple of (" + ", ".join(_type_name(a) for a in args) + ")"
    if origin is dict and args:
        return f"dict of {_type_name(args[0])} to {_type_name(args[1])}"
    if origin is not None:
        return getattr(origin, "__name__", str(origin))
    if isinstance(tp, type):
        return tp.__name__
    return re.sub(r"\b(typing|acoustics_casadi(\.\w+)*|numpy)\.", "", str(tp))


def _default(f) -> str:
    if f.default is not dataclasses.MISSING:
        return f"`{f.default!r}`"
    if f.default_factory is not dataclasses.MISSING:          # type: ignore[misc]
        try:
            value = f.default_factory()                          # type: ignore[misc]
            if dataclasses.is_dataclass(value):
                return f"`{type(value).__name__}()`"             # not the repr of every field
            return f"`{value!r}`"
        except Exception:  # noqa: BLE001 - shown as "factory" only
            return "(factory)"
    return "required"


_ROLE = re.compile(r":(?:class|mod|func|meth|attr|data|exc):`~?(?:[\w.]+\.)?(\w+)`")


def _cell(text: str) -> str:
    """Text for a table cell: one line, ``|`` escaped, Sphinx roles as plain code (the pages are
    read on GitHub too, where ``:class:`X``` would show as it is written)."""
    text = _ROLE.sub(r"`\1`", " ".join(str(text).split()))
    return text.replace("|", "\\|")


def _nested(tp, seen) -> list:
    """Dataclasses named in a type annotation (``list[ControllerResult]``, ``X | None``)."""
    out = []
    for arg in (typing.get_args(tp) or ()):
        out += _nested(arg, seen)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type) and tp not in seen:
        out.append(tp)
    return out


def dataclass_reference_markdown(classes, title: str = "", intro: str = "") -> str:
    """A MyST page with one table per dataclass: field, type, default, description.

    Parameters
    ----------
    classes : sequence of type
        Dataclasses; dataclasses named in their field types are documented too (after them).
    title : str
        The page's heading.
    intro : str
        A paragraph under the heading.

    Returns
    -------
    str
        Markdown. A field's description comes from its ``metadata["doc"]``, else from the
        ``Attributes`` (or ``Parameters``) section of the class docstring.
    """
    todo, seen = list(classes), []
    parts = [_HEADER, f"# {title or 'Reference'}\n"]
    if intro:
        parts.append(intro.strip() + "\n")
    while todo:
        cls = todo.pop(0)
        if cls in seen:
            continue
        seen.append(cls)
        try:
            hints = typing.get_type_hints(cls)
        except Exception:  # noqa: BLE001 - unresolvable forward references: the annotation text
            hints = {}
        docs = {}
        for base in reversed(cls.__mro__):           # inherited fields keep their base's text
            if dataclasses.is_dataclass(base):
                docs.update({k: v for k, v in _docstring_fields(base).items() if v or k not in docs})
        summary = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        parts.append(f"## `{cls.__name__}`\n")
        if summary:
            parts.append(summary + "\n")
        parts.append("| field | type, default | description |\n|---|---|---|")
        for f in dataclasses.fields(cls):
            tp = hints.get(f.name, f.type)
            doc = f.metadata.get("doc") if f.metadata else None
            doc = doc or docs.get(f.name, "")
            default = _default(f)
            kind = f"{_type_name(tp)}, " + (default if default == "required" else f"default {default}")
            parts.append(f"| `{f.name}` | {_cell(kind)} | {_cell(doc)} |")
            todo += [c for c in _nested(tp, seen) if c not in todo]
        parts.append("")
    return "\n".join(parts) + "\n"


# ----------------------------------------------------------------------------- model file
_MODEL_INTRO = """\
A model file is TOML. Every key is checked when the file is loaded: an unknown key, a missing
required key, a wrong type or a value out of range is an error naming the file, the line and the
key. Units are SI; frequencies in Hz. One section per table; a table whose keys depend on its
`kind` has one section per kind.
"""


def model_file_markdown() -> str:
    """The model-file reference: one section per table, a row per key (key, type with its unit,
    default, allowed values, description), from ``acoustics_casadi.config.reference_rows()``."""
    from acoustics_casadi.config.reference import reference_rows

    parts, table = [_HEADER, "# Model-file reference\n", _MODEL_INTRO], None
    for tbl, key, typ, unit, default, allowed, desc in reference_rows():
        if tbl != table:
            table = tbl
            parts.append(f"\n## `{tbl}`\n\n| key | type (unit) | default | description; allowed values |\n"
                         "|---|---|---|---|")
        typ = typ if unit in ("-", "", None) else f"{typ} ({unit})"
        desc = "; ".join(x for x in (desc, f"allowed: {allowed}" if allowed else "") if x)
        parts.append(f"| `{key}` | {_cell(typ)} | {_cell(default)} | {_cell(desc)} |")
    return "\n".join(parts) + "\n"


# ----------------------------------------------------------------------------- results file
_RESULTS_INTRO = """\
`results.json` in a results folder holds the typed results of the run below, as JSON (numbers
in SI units, frequencies in Hz, levels in dB with the reference stated in its `units` entry).
The other files of the folder: `report.md` and `report.html` (the same tables and figures for
people), `spectra.csv` and `impulse.csv` (the curves, with header rows), the figures (PNG at
200 dpi, and PDF/SVG when `[report] formats` asks), `model.toml` and `resolved.json` (the model
file as given and with every default filled in) and `systems/<name>.npz` (every state space the
run used: `A, B, C, D, input_names, output_names, description`; controllers follow `u = K y`).
"""


def results_file_markdown() -> str:
    """The results-file reference from ``acoustics_casadi.persistence.results`` (``RunResult`` and what it
    holds), or a placeholder page until that module exists."""
    try:
        mod = importlib.import_module("acoustics_casadi.persistence.results")
    except ImportError:
        mod = None
    names = ["RunResult", "ControllerResult"] + list(getattr(mod, "__all__", []))   # every dataclass
    roots = [getattr(mod, n) for n in dict.fromkeys(names) if mod is not None and hasattr(mod, n)]
    roots = [c for c in roots if dataclasses.is_dataclass(c) and isinstance(c, type)]
    if roots:
        return dataclass_reference_markdown(roots, "Results-file reference", _RESULTS_INTRO)
    return (_HEADER + "# Results-file reference\n\n" + _RESULTS_INTRO + "\n"
            "The typed results (`acoustics_casadi.persistence.results`) are not part of this build; the keys of "
            "`results.json` are described in the README, section *Outputs of `run`*.\n")


# ----------------------------------------------------------------------------- the committed files
#: the generated pages, relative to docs/, and what makes each
PAGES = {"reference/model-file.md": model_file_markdown,
         "reference/results-file.md": results_file_markdown}
#: figures of a run of examples/room/room.toml the tutorial shows: file in the run -> docs/images/
TUTORIAL_IMAGES = {"geometry.png": "tutorial_geometry.png",
                   "mode_shapes.png": "tutorial_mode_shapes.png",
                   "controllers.png": "tutorial_controllers.png"}


def stale_pages(docs_dir) -> list:
    """The generated pages under ``docs_dir`` that differ from what the code generates now.

    Parameters
    ----------
    docs_dir : str or Path
        The ``docs/`` folder.

    Returns
    -------
    list of str
        Their paths relative to ``docs_dir`` (empty: every page is current).
    """
    docs = Path(docs_dir)
    return [rel for rel, make in PAGES.items()
            if not (docs / rel).is_file() or (docs / rel).read_text(encoding="utf-8") != make()]


def write_pages(docs_dir) -> list:
    """Write the generated pages into ``docs_dir``; returns those that changed."""
    docs, changed = Path(docs_dir), []
    for rel, make in PAGES.items():
        path, text = docs / rel, make()
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8")
            changed.append(rel)
    return changed


def tutorial_images(out_dir, width_px: int = 1100, colors: int = 128) -> list:
    """The figures ``docs/tutorial.md`` shows, from a run of ``examples/room/room.toml``, at a
    size for a web page (``width_px`` wide, a palette of ``colors``: well under 150 KB each).

    Parameters
    ----------
    out_dir : str or Path
        Where to write them (``docs/images``).
    width_px : int
        Width of each image, pixels (the run's figures are 200 dpi).
    colors : int
        Palette size of the PNG.

    Returns
    -------
    list of Path
        The files written.
    """
    import tempfile

    from PIL import Image

    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.run.pipeline import run_model

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = Path(__file__).resolve().parents[2] / "examples" / "room" / "room.toml"
    files = []
    with tempfile.TemporaryDirectory() as tmp:
        run_model(load_model(model), Path(tmp) / "room", force=True)
        for src, dst in TUTORIAL_IMAGES.items():
            img = Image.open(Path(tmp) / "room" / src).convert("RGB")
            h = round(img.height * width_px / img.width)
            img = img.resize((width_px, h), Image.LANCZOS).quantize(colors=colors)
            img.save(out / dst, optimize=True)
            files.append(out / dst)
    return files


# ----------------------------------------------------------------------------- Sphinx
def _check(app):
    from sphinx.util import logging

    for rel in stale_pages(app.srcdir):
        logging.getLogger(__name__).warning(
            f"docs/{rel} is not what the code generates now: run `python scripts/make_references.py`")


def setup(app):
    app.connect("builder-inited", _check)
    return {"version": "2", "parallel_read_safe": True, "parallel_write_safe": True}
