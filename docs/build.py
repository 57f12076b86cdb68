"""Build the API reference with Sphinx, warnings as errors: ``python docs/build.py [OUT]``.

OUT defaults to ``docs/_build/html``. Needs the dev extra (``pip install -e ".[dev]"``).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def build(out: Path) -> int:
    """Sphinx's exit status for an HTML build of ``docs/`` into ``out`` (-W: warnings fail)."""
    from sphinx.cmd.build import build_main

    return build_main(["-W", "--keep-going", "-q", "-b", "html", str(DOCS), str(out)])


if __name__ == "__main__":
    raise SystemExit(build(Path(sys.argv[1]) if len(sys.argv) > 1 else DOCS / "_build" / "html"))
