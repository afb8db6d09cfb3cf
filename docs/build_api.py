"""Build the API reference from the docstrings with pdoc, failing on any warning.

Run from the repository root (extra ``dev``, which installs pdoc)::

    python3 docs/build_api.py            # HTML into build/api/ (gitignored)
    python3 docs/build_api.py -o DIR     # somewhere else

It documents the package ``vofabrik`` and every module below it, whatever the folder layout.
pdoc reports what it cannot render (an annotation it cannot resolve, a module it cannot import,
a broken cross reference) as a Python warning; each one is printed and the exit code is 1, so CI
keeps the reference warning-free. Open ``build/api/index.html`` (or ``vofabrik.html``) to read it.
"""

from __future__ import annotations

import argparse
import os
import pkgutil
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def build(output: Path) -> list[str]:
    """Render the reference into ``output``; return the warnings pdoc raised (empty: clean)."""
    # matplotlib asks fontconfig for the fonts on import: let pdoc allow that subprocess
    os.environ.setdefault("PDOC_ALLOW_EXEC", "1")
    os.environ.setdefault("MPLBACKEND", "Agg")
    import pdoc.doc
    import pdoc.render

    pdoc.render.configure(
        docformat="google",  # Google sections; reST roles are converted too,
        footer_text="vofabrik",
        show_source=True,
        search=True,
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # pdoc.pdoc() without its walk: pdoc follows a package's __all__, which names the API
        # rather than the modules, so the modules come from modules() instead
        docs = {name: pdoc.doc.Module.from_name(name) for name in modules()}
        output.mkdir(parents=True, exist_ok=True)
        for mod in docs.values():
            html = pdoc.render.html_module(mod, docs)
            path = output / f"{mod.fullname.replace('.', '/')}.html"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(html, encoding="utf-8")
        (output / "index.html").write_text(pdoc.render.html_index(docs), encoding="utf-8")
        (output / "search.js").write_text(pdoc.render.search_index(docs), encoding="utf-8")
    return [f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}" for w in caught]


def modules() -> list[str]:
    """``vofabrik`` and every public module below it (no part of the name starts with ``_``)."""
    import vofabrik

    names = ["vofabrik"]

    def failed(name: str) -> None:
        warnings.warn(f"cannot import {name}: {sys.exc_info()[1]!r}", stacklevel=1)

    for info in pkgutil.walk_packages(vofabrik.__path__, "vofabrik.", onerror=failed):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "build" / "api", help="output dir")
    args = ap.parse_args(argv)
    found = build(args.output)
    for line in found:
        print(line, file=sys.stderr)
    if found:
        print(f"api docs: {len(found)} warning(s)", file=sys.stderr)
        return 1
    print(f"api docs: {args.output / 'index.html'}, no warnings")
    return 0


if __name__ == "__main__":
    sys.exit(main())
