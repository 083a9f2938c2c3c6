"""The pieces every HTML page of a report is made of: the style sheet, figures, numbers."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from urllib.parse import quote

from ..profile.schema import limit_text


def _img(path: Path, alt: str) -> str:
    """A figure embedded in the page; a tap or click opens its file (in the ``figures``
    folder beside the page) at full size, which is how a phone reads a grid of panels."""
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    href = quote(f"{path.parent.name}/{path.name}")
    return (
        f'<figure><a href="{href}"><img src="data:image/png;base64,{data}" '
        f'alt="{html.escape(alt)}"></a><figcaption>{html.escape(alt)}</figcaption></figure>'
    )


def wrappable(name: str) -> str:
    """A long dotted or snake_case name, escaped, that a narrow column may break after a
    dot or an underscore (``references.switch.threshold_m``)."""
    return html.escape(name).replace(".", ".<wbr>").replace("_", "_<wbr>")


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _limit_text(lim: dict | None, ge: str = "&ge;", le: str = "&le;") -> str:
    """A limit of the run's summary ({"min": .., "max": ..}) as the report prints it."""
    return limit_text(lim.get("min"), lim.get("max"), ge, le) if lim else ""


CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#1d1d1f;
background:#fafafa;line-height:1.45}
main{max-width:1100px;margin:0 auto;padding:1rem}
h1{font-size:1.5rem;margin:.2rem 0 .8rem}h2{font-size:1.2rem;margin-top:2rem;
border-bottom:1px solid #ddd;padding-bottom:.2rem}
.verdict{padding:1rem 1.2rem;border-radius:8px;font-size:1.15rem;font-weight:600;margin:1rem 0}
.pass{background:#e6f4ea;color:#0b5d1e;border:1px solid #8fd19e}
.fail{background:#fde8e8;color:#8a1111;border:1px solid #f3a3a3}
.partial{background:#fff4e0;color:#7a4b00;border:1px solid #f0c36d}
.verdict small{display:block;font-weight:400;font-size:.95rem;margin-top:.3rem}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch}
table{border-collapse:collapse;font-size:.9rem;background:#fff;min-width:100%}
th,td{border-bottom:1px solid #e3e3e3;padding:.35rem .55rem;text-align:right;white-space:nowrap}
th{background:#f0f0f0;position:sticky;top:0}td:first-child,th:first-child{text-align:left}
.record th,.record td{text-align:left;white-space:normal;vertical-align:top}
.record th{position:static;width:32%;font-weight:600}
td.bad{color:#b00020;font-weight:600}td.def{white-space:normal;text-align:left;color:#555;
min-width:16rem}
figure{margin:1rem 0;background:#fff;border:1px solid #e3e3e3;border-radius:6px;padding:.5rem}
img{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{font-size:.85rem;color:#555;text-align:center;margin-top:.3rem}
pre{background:#fff;border:1px solid #e3e3e3;padding:.8rem;overflow-x:auto;font-size:.8rem}
dl{display:grid;grid-template-columns:max-content 1fr;gap:.2rem 1rem;font-size:.9rem}
dt{font-weight:600}dd{margin:0;overflow-wrap:anywhere}
details{margin:.6rem 0;font-size:.9rem}summary{cursor:pointer;color:#1f5fa8}
@media (max-width:600px){main{padding:.5rem}th,td{padding:.25rem .3rem;font-size:.78rem}
th{white-space:normal}}
@media (max-width:600px){main{padding:.6rem}h1{font-size:1.2rem}table{font-size:.8rem}}
"""


def _page(title: str, body: str) -> str:
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head>"
        f"<body><main>{body}</main></body></html>\n"
    )
