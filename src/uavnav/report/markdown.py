"""A small Markdown → HTML converter for the report (headings, paragraphs, lists, pipe tables,
images, links, code blocks, **bold**, `code`), so the report needs no extra package."""

from __future__ import annotations

import html
import re

_STYLE = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.92em}
th,td{border:1px solid #bbb;padding:4px 8px;text-align:left}th{background:#f0f0f0}
img{max-width:100%;border:1px solid #ddd}pre{background:#f6f6f6;padding:0.8em;overflow:auto}
code{background:#f3f3f3;padding:0 3px}"""


_BULLET = re.compile(r"^[-*]\s+")


def inline(text: str) -> str:
    """Escape ``text`` and render images, links, bold and inline code."""
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"!\[([^\]]*)\]\(([^)]+)\)", r'<img src="\2" alt="\1">', out)
    out = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r'<a href="\2">\1</a>', out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def to_html(markdown: str, title: str = "report") -> str:
    """A full HTML page from ``markdown``."""
    lines = markdown.splitlines()
    body: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body.append("<pre><code>" + html.escape("\n".join(lines[i + 1 : j])) + "</code></pre>")
            i = j + 1
        elif m := re.match(r"(#{1,6})\s+(.*)", line):
            level = len(m.group(1))
            body.append(f"<h{level}>{inline(m.group(2))}</h{level}>")
            i += 1
        elif line.startswith("|") and i + 1 < len(lines) and re.match(r"\|?\s*:?-", lines[i + 1]):
            head = "".join(f"<th>{inline(c)}</th>" for c in _cells(line))
            rows, j = [], i + 2
            while j < len(lines) and lines[j].startswith("|"):
                rows.append(
                    "<tr>" + "".join(f"<td>{inline(c)}</td>" for c in _cells(lines[j])) + "</tr>"
                )
                j += 1
            body.append(
                f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"
            )
            i = j
        elif re.match(r"[-*]\s+", line):
            items, j = [], i
            while j < len(lines) and re.match(r"[-*]\s+", lines[j]):
                items.append("<li>" + inline(_BULLET.sub("", lines[j])) + "</li>")
                j += 1
            body.append("<ul>" + "".join(items) + "</ul>")
            i = j
        elif not line.strip():
            i += 1
        else:
            para, j = [], i
            while (
                j < len(lines) and lines[j].strip() and not re.match(r"(#|```|\||[-*]\s)", lines[j])
            ):
                para.append(lines[j])
                j += 1
            body.append(f"<p>{inline(' '.join(para))}</p>")
            i = j
    return (
        f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    )
