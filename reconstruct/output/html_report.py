"""A report as one self-contained HTML file: the Markdown report rendered (markdown-it, CommonMark + tables), its
figures embedded as data: URIs, a small inline stylesheet, no scripts and no external requests.

Raw HTML in the Markdown (case titles and descriptions are user text) is escaped, not passed through, and an image
whose source is not one of the embedded figures becomes a plain link, so the file never fetches anything when it is
opened."""

from __future__ import annotations

import base64
import html

from markdown_it import MarkdownIt

MIME = {".png": "image/png", ".svg": "image/svg+xml"}

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.45;
       color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; }
th, td { border: 1px solid #bbb; padding: 0.2rem 0.5rem; text-align: left; vertical-align: top; }
code { background: #f3f3f3; padding: 0 0.2rem; word-break: break-all; }
img { max-width: 100%; height: auto; border: 1px solid #ddd; }
"""


def data_uri(name: str, data: bytes) -> str:
    suffix = name[name.rfind("."):].lower()
    return f"data:{MIME[suffix]};base64,{base64.b64encode(data).decode('ascii')}"


def html_report(markdown_text: str, images: dict[str, tuple[str, bytes]] | None = None, *, title: str = "") -> str:
    """The HTML document of ``markdown_text``. ``images`` maps an image source used in the Markdown (the relative
    link of a figure) to (file name, bytes), embedded in its place."""
    images = images or {}
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(markdown_text)
    for tok in tokens:
        for child in tok.children or []:
            if child.type != "image":
                continue
            src = child.attrGet("src") or ""
            if src in images:
                name, data = images[src]
                child.attrSet("src", data_uri(name, data))
            else:  # not ours: never fetched, shown as a link to click
                child.type, child.tag = "text", ""
                child.content = f"[image: {child.content or src}] ({src})"
                child.children = None
    body = md.renderer.render(tokens, md.options, {})
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n")
