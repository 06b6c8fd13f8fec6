"""The report as one self-contained HTML page, for viewers that do not render Markdown.

``index.md`` renders on GitHub (and in any Markdown viewer) with its figures, which it links by
relative path. MLflow's artifact viewer shows a ``.md`` file as plain text, but renders an
``.html`` file; its pages cannot follow relative links, so every figure is embedded in the page
as a ``data:`` URI. The Markdown is converted by Python-Markdown (with its ``tables`` extension),
not by hand.
"""

from __future__ import annotations

import base64
import html
import os
import re
from pathlib import Path

from pipeline.atomic import atomic_write_text, read_bytes

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; line-height: 1.45; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: right; }
th:first-child, td:first-child { text-align: left; }
img { max-width: 100%; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""

_IMG_SRC = re.compile(r'(<img\b[^>]*?\bsrc=")([^"]+)(")')


def _inline_images(body: str, root: Path) -> str:
    """Replace the ``src`` of every ``<img>`` that names a PNG under ``root`` with its bytes (read
    through the run folder's descriptor when it is guarded: :func:`pipeline.atomic.read_bytes`)."""
    from pipeline.atomic import is_guarded

    guarded = is_guarded(Path(root) / "index.md")
    root = Path(os.path.abspath(root)) if guarded else root.resolve()

    def repl(m: re.Match) -> str:
        src = html.unescape(m.group(2))
        if "://" in src or src.startswith("data:"):
            return m.group(0)
        path = Path(os.path.normpath(root / src)) if guarded else (root / src).resolve()
        if root not in path.parents or path.suffix.lower() != ".png":
            return m.group(0)
        try:
            data = base64.b64encode(read_bytes(path)).decode("ascii")
        except OSError:  # missing, or not a regular file below the folder (a link is not followed)
            return m.group(0)
        return f"{m.group(1)}data:image/png;base64,{data}{m.group(3)}"

    return _IMG_SRC.sub(repl, body)


_LINK = re.compile(r'<a\b[^>]*?\bhref="([^"]+)"[^>]*>(.*?)</a>', re.S)


def _unlink_folders(body: str, root: Path) -> str:
    """Keep a relative link only where it names a file under ``root`` (one the page's viewer can
    open beside it); a link to a folder (``runs/``) or to nothing becomes its text."""
    root = root.resolve()

    def repl(m: re.Match) -> str:
        href = html.unescape(m.group(1))
        if "://" in href or href.startswith(("#", "mailto:", "data:")):
            return m.group(0)
        path = (root / href.split("#", 1)[0]).resolve()
        return m.group(0) if path.is_file() and root in path.parents else m.group(2)

    return _LINK.sub(repl, body)


def markdown_to_html(markdown_text: str, root: Path, title: str) -> str:
    """A standalone HTML page of ``markdown_text``, its PNG figures (relative to ``root``) inlined
    and its links to folders made text."""
    import markdown

    body = markdown.markdown(markdown_text, extensions=["tables"], output_format="html")
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n<body>\n"
            f"{_unlink_folders(_inline_images(body, root), root)}\n</body></html>\n")


def write_report_html(index_md: Path, title: str) -> Path:
    """Write ``index.html`` beside ``index.md`` (atomically) and return its path."""
    index_md = Path(index_md)
    out = index_md.with_suffix(".html")
    text = read_bytes(index_md).decode("utf-8")  # through the run folder's descriptor, as it was written
    atomic_write_text(out, markdown_to_html(text, index_md.parent, title))
    return out
