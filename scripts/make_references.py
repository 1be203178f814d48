"""Regenerate the committed references of the documentation (docs/_ext/refgen.py).

Usage::

    python scripts/make_references.py            # docs/reference/model-file.md, results-file.md
    python scripts/make_references.py --check    # exit 1 when a committed page is out of date
    python scripts/make_references.py --images   # also docs/images/tutorial_*.png (a run, ~20 s)
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def refgen():
    """docs/_ext/refgen.py as a module."""
    spec = importlib.util.spec_from_file_location("refgen", DOCS / "_ext" / "refgen.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare, write nothing")
    ap.add_argument("--images", action="store_true", help="also the tutorial's figures")
    args = ap.parse_args(argv)
    rg = refgen()
    if args.check:
        stale = rg.stale_pages(DOCS)
        for rel in stale:
            print(f"docs/{rel} is out of date: run python scripts/make_references.py")
        return 1 if stale else 0
    for rel in rg.write_pages(DOCS):
        print(f"wrote docs/{rel}")
    if args.images:
        import matplotlib

        matplotlib.use("Agg")
        for p in rg.tutorial_images(DOCS / "images"):
            print(f"wrote {p.relative_to(ROOT)} ({p.stat().st_size / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
