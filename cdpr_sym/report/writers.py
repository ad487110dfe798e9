"""Writers of a :class:`~cdpr_sym.report.document.Document`: Markdown and one-file HTML.

``index.md`` references its figures as PNG files beside it; ``index.html`` embeds the same
PNGs as base64 ``data:`` URIs, so it is one file to send to a colleague. Both come from the
same blocks (see :mod:`cdpr_sym.report.document` for the inline markup).
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path
from typing import Any

from cdpr_sym.report.document import (
    FAILED,
    BulletList,
    Code,
    Details,
    Document,
    Figure,
    Paragraph,
    Section,
    Table,
)

_INLINE = re.compile(r"`([^`]+)`|\*\*(.+?)\*\*")


# -- Markdown -------------------------------------------------------------------------------


def _md_cell(text: str) -> str:
    """A table cell: one line, pipes escaped."""
    return " ".join(str(text).split()).replace("|", "\\|") or " "


def _md_blocks(blocks: list[Any], out: list[str]) -> None:
    for block in blocks:
        if isinstance(block, Paragraph):
            out += [block.text, ""]
        elif isinstance(block, BulletList):
            out += [f"- {item}" for item in block.items] + [""]
        elif isinstance(block, Table):
            if block.caption:
                out += [block.caption, ""]
            align = block.align or "l" * len(block.header)
            out.append("| " + " | ".join(_md_cell(h) for h in block.header) + " |")
            out.append("|" + "|".join("---:" if a == "r" else "---" for a in align) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in block.rows]
            out.append("")
        elif isinstance(block, Figure):
            out += [f"![{alt_text(block.caption)}]({block.file})", "", f"*{block.caption}*", ""]
        elif isinstance(block, Code):
            fence = "````" if "```" in block.text else "```"
            out += [fence + "text", block.text.rstrip("\n"), fence, ""]
        elif isinstance(block, Details):
            out += ["<details>", f"<summary>{html.escape(block.summary)}</summary>", ""]
            _md_blocks(block.blocks, out)
            out += ["</details>", ""]
        else:  # pragma: no cover - a programming error
            raise TypeError(f"unknown block {type(block).__name__}")


#: Alt texts take the caption's sentences while they fit in this many characters; the first
#: sentence is always taken whole, however long (an alt text is never cut inside a sentence).
ALT_LENGTH = 160
#: A sentence ends at . ! or ? before a space and a capital, digit or bracket, except after
#: an abbreviation (e.g. i.e. vs. cf.).
_SENTENCE_END = re.compile(
    r"(?<=[.!?])(?<!\be\.g\.)(?<!\bi\.e\.)(?<!\bvs\.)(?<!\bcf\.)\s+(?=[A-Z0-9(])"
)


def alt_text(caption: str) -> str:
    """The alt text of a figure: the caption on one line without brackets, as whole
    sentences: the first, and the following ones while the text stays within
    :data:`ALT_LENGTH` characters; it ends with a full stop (or ! or ?).

    >>> alt_text("The robot [home]. Cables in colour.")
    'The robot home. Cables in colour.'
    >>> alt_text("A first sentence. " + "X" * 200 + ".")
    'A first sentence.'
    """
    clean = re.sub(r"[\[\]]", "", " ".join(caption.split()))
    sentences = _SENTENCE_END.split(clean) if clean else [""]
    alt = sentences[0]
    for sentence in sentences[1:]:
        if len(alt) + 1 + len(sentence) > ALT_LENGTH:
            break
        alt += " " + sentence
    return alt if alt.endswith((".", "!", "?")) else alt + "."


def _status_md(section: Section) -> str:
    return "**FAILED**" if section.status == FAILED else "ok"


def to_markdown(doc: Document) -> str:
    """The Markdown text of ``index.md``."""
    out = [f"# {doc.title}", ""]
    out += [line for line in doc.intro] + [""]
    out += ["## Summary", ""]
    out.append("| # | stage | status | time [s] | result |")
    out.append("|---:|---|---|---:|---|")
    for i, s in enumerate(doc.sections, 1):
        result = s.error if s.status == FAILED else s.summary
        out.append(
            f"| {i} | [{_md_cell(s.title)}](#{_anchor(i, s)}) | {_status_md(s)} | "
            f"{s.seconds:.1f} | {_md_cell(result or '')} |"
        )
    out.append("")
    for i, s in enumerate(doc.sections, 1):
        out += [f"## {i}. {s.title}", ""]
        if s.status == FAILED:
            out += [f"**FAILED**: {s.error}", ""]
        _md_blocks(s.blocks, out)
    return "\n".join(out).rstrip("\n") + "\n"


def _anchor(index: int, section: Section) -> str:
    """The anchor GitHub gives the heading ``## {index}. {title}``."""
    text = f"{index}. {section.title}".lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


# -- HTML -----------------------------------------------------------------------------------

_CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; max-width: 1100px;
       margin: 2em auto; padding: 0 1em; color: #1d1d1f; line-height: 1.45; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: .15em; margin-top: 2em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; vertical-align: top; }
th { background: #f0f0f3; }
td.r { text-align: right; font-variant-numeric: tabular-nums; }
tr:nth-child(even) td { background: #fafafc; }
code, pre { font-family: "SFMono-Regular", Consolas, Menlo, monospace; font-size: 0.9em; }
pre { background: #f6f8fa; padding: .7em; overflow-x: auto; border-radius: 4px; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-style: italic; color: #444; font-size: 0.92em; }
.ok { color: #1a7f37; font-weight: bold; }
.failed { color: #cf222e; font-weight: bold; }
.error { border-left: 4px solid #cf222e; background: #fff5f5; padding: .5em .8em; }
details { margin: .5em 0 1em; }
summary { cursor: pointer; color: #0550ae; }
.intro { color: #444; }
"""


def _inline(text: str) -> str:
    """HTML of a text with the inline markup (code spans, bold); all else escaped."""
    parts: list[str] = []
    pos = 0
    for match in _INLINE.finditer(str(text)):
        parts.append(html.escape(text[pos : match.start()]))
        if match.group(1) is not None:
            parts.append(f"<code>{html.escape(match.group(1))}</code>")
        else:
            parts.append(f"<strong>{html.escape(match.group(2))}</strong>")
        pos = match.end()
    parts.append(html.escape(str(text)[pos:]))
    return "".join(parts)


def _image_uri(folder: Path, name: str) -> str:
    data = (folder / name).read_bytes()
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _html_blocks(blocks: list[Any], folder: Path, out: list[str]) -> None:
    for block in blocks:
        if isinstance(block, Paragraph):
            out.append(f"<p>{_inline(block.text)}</p>")
        elif isinstance(block, BulletList):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in block.items) + "</ul>")
        elif isinstance(block, Table):
            if block.caption:
                out.append(f"<p>{_inline(block.caption)}</p>")
            align = block.align or "l" * len(block.header)
            out.append("<table><thead><tr>")
            out.append("".join(f"<th>{_inline(h)}</th>" for h in block.header))
            out.append("</tr></thead><tbody>")
            for row in block.rows:
                cells = "".join(
                    f'<td class="r">{_inline(c)}</td>' if a == "r" else f"<td>{_inline(c)}</td>"
                    for c, a in zip(row, align, strict=True)
                )
                out.append(f"<tr>{cells}</tr>")
            out.append("</tbody></table>")
        elif isinstance(block, Figure):
            out.append(
                f'<figure><img src="{_image_uri(folder, block.file)}" '
                f'alt="{html.escape(alt_text(block.caption))}"><figcaption>{_inline(block.caption)}'
                "</figcaption></figure>"
            )
        elif isinstance(block, Code):
            out.append(f"<pre>{html.escape(block.text.rstrip())}</pre>")
        elif isinstance(block, Details):
            out.append(f"<details><summary>{_inline(block.summary)}</summary>")
            _html_blocks(block.blocks, folder, out)
            out.append("</details>")
        else:  # pragma: no cover - a programming error
            raise TypeError(f"unknown block {type(block).__name__}")


def to_html(doc: Document, folder: Path) -> str:
    """The text of ``index.html``: one file, the figures of ``folder`` embedded."""
    title = html.escape(doc.title)
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{title}</title><style>{_CSS}</style></head><body>",
        f"<h1>{title}</h1>",
    ]
    out += [f'<p class="intro">{_inline(line)}</p>' for line in doc.intro]
    out.append("<h2>Summary</h2><table><thead><tr><th>#</th><th>stage</th><th>status</th>")
    out.append("<th>time [s]</th><th>result</th></tr></thead><tbody>")
    for i, s in enumerate(doc.sections, 1):
        status = (
            '<span class="failed">FAILED</span>'
            if s.status == FAILED
            else ('<span class="ok">ok</span>')
        )
        result = s.error if s.status == FAILED else s.summary
        out.append(
            f'<tr><td class="r">{i}</td><td><a href="#{s.key}">{_inline(s.title)}</a></td>'
            f'<td>{status}</td><td class="r">{s.seconds:.1f}</td>'
            f"<td>{_inline(result or '')}</td></tr>"
        )
    out.append("</tbody></table>")
    for i, s in enumerate(doc.sections, 1):
        out.append(f'<h2 id="{s.key}">{i}. {_inline(s.title)}</h2>')
        if s.status == FAILED:
            out.append(
                '<div class="error"><p><span class="failed">FAILED</span>: '
                f"{_inline(s.error or '')}</p>"
            )
            if s.traceback:
                out.append("<details><summary>traceback</summary>")
                out.append(f"<pre>{html.escape(s.traceback.rstrip())}</pre></details>")
            out.append("</div>")
        _html_blocks(s.blocks, folder, out)
    out.append("</body></html>")
    return "\n".join(out) + "\n"
