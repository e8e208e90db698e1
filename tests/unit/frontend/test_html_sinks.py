"""All HTML the dashboard writes goes through format.js's ``setHtml``/``insertHtml``, which
take only ``html`…``` fragments (every interpolation escaped): a forgotten ``esc()`` cannot
open an XSS hole."""

import re
from pathlib import Path

FRONTEND = Path(__file__).resolve().parents[3] / "frontend"
JS = FRONTEND / "static" / "js"
# Ways to hand a string to the HTML parser.
SINK = re.compile(
    r"\.(innerHTML|outerHTML)\s*[+]?=|insertAdjacentHTML\s*\(|document\.write|\.srcdoc\s*="
)
# The two gates, and only them, in format.js.
GATES = {
    "element.innerHTML = checked(fragment);",
    "element.insertAdjacentHTML(position, checked(fragment));",
}


def sinks(text: str) -> list[tuple[int, str]]:
    return [
        (n, line.strip())
        for n, line in enumerate(text.splitlines(), 1)
        if SINK.search(line) and not line.strip().startswith(("//", "*", "/*"))
    ]


def test_only_format_js_writes_html():
    found = {
        f"{path.relative_to(FRONTEND)}:{n}": line
        for path in sorted(JS.glob("*.js")) + sorted(FRONTEND.glob("*.html"))
        for n, line in sinks(path.read_text(encoding="utf-8"))
    }
    gates = {w: line for w, line in found.items() if w.startswith("static/js/format.js:")}
    others = {where: line for where, line in found.items() if where not in gates}
    assert others == {}, "write HTML with setHtml(el, html`…`) from format.js"
    assert set(gates.values()) == GATES


def test_the_check_sees_an_assignment():
    # The pattern itself must catch the forms that bypass the helper.
    assert sinks("list.innerHTML = `<li>${name}</li>`;")
    assert sinks("el.innerHTML += more;")
    assert sinks('button.insertAdjacentHTML("afterend", text);')
    assert not sinks("setHtml(list, html`<li>${name}</li>`);")


def test_format_js_gates_check_their_argument():
    text = (JS / "format.js").read_text(encoding="utf-8")
    checked = re.search(r"function checked\(fragment\) \{(.*?)\n\}", text, re.S)
    assert checked and "instanceof SafeHtml" in checked.group(1) and "throw" in checked.group(1)
