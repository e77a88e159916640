"""Self-contained HTML (figures embedded as base64 PNG) and Markdown pages from one list of blocks.

Blocks: ("h1"|"h2"|"p", text), ("table", (header, rows)), ("img", path), ("pre", text).
"""
from __future__ import annotations

import base64
import html
from pathlib import Path

_CSS = """body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}table{border-collapse:collapse;margin:0.8em 0;font-size:0.92em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f3f3f3}td:first-child,th:first-child
{text-align:left}img{max-width:100%;border:1px solid #eee;margin:0.5em 0}pre{background:#f7f7f7;padding:0.6em;
overflow-x:auto;font-size:0.85em}.ok{color:#1a7f37}.bad{color:#b42318}"""


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def to_html(title: str, blocks) -> str:
    out = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
           f"<style>{_CSS}</style></head><body>"]
    for kind, val in blocks:
        if kind in ("h1", "h2", "h3"):
            out.append(f"<{kind}>{html.escape(val)}</{kind}>")
        elif kind == "p":
            out.append(f"<p>{html.escape(val)}</p>")
        elif kind == "pre":
            out.append(f"<pre>{html.escape(val)}</pre>")
        elif kind == "table":
            header, rows = val
            out.append("<table><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in header) + "</tr>")
            for r in rows:
                out.append("<tr>" + "".join(f"<td>{html.escape(_fmt(c))}</td>" for c in r) + "</tr>")
            out.append("</table>")
        elif kind == "img":
            data = base64.b64encode(Path(val).read_bytes()).decode()
            out.append(f"<img alt='{html.escape(Path(val).name)}' src='data:image/png;base64,{data}'>")
    out.append("</body></html>")
    return "\n".join(out)


def to_markdown(title: str, blocks, base: Path) -> str:
    out = []
    for kind, val in blocks:
        if kind == "h1":
            out.append(f"# {val}\n")
        elif kind == "h2":
            out.append(f"## {val}\n")
        elif kind == "h3":
            out.append(f"### {val}\n")
        elif kind == "p":
            out.append(f"{val}\n")
        elif kind == "pre":
            out.append(f"```\n{val}\n```\n")
        elif kind == "table":
            header, rows = val
            out.append("| " + " | ".join(map(str, header)) + " |")
            out.append("|" + "---|" * len(header))
            for r in rows:
                out.append("| " + " | ".join(_fmt(c) for c in r) + " |")
            out.append("")
        elif kind == "img":
            out.append(f"![{Path(val).stem}]({Path(val).relative_to(base)})\n")
    return "\n".join(out)


def write(out_dir: Path, stem: str, title: str, blocks) -> tuple[Path, Path]:
    out_dir = Path(out_dir)
    h = out_dir / f"{stem}.html"
    m = out_dir / f"{stem}.md"
    h.write_text(to_html(title, blocks))
    m.write_text(to_markdown(title, blocks, out_dir))
    return h, m
