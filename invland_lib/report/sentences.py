"""The project's generated sentences: one Jinja2 template, ``templates/sentences.md.j2``, one block per topic.

Every sentence the report (``index.html``), README's generated blocks (``invland_lib.report.readme``) and
the notebooks show is rendered here by :func:`sentence` from a dict of values. The values come from
the tables the pipeline writes (a row of a summary, claims, effects or sweep table, or a small
function of one that returns numbers and flags, never words), so a sentence can hold no number
that is not in a table. The template only phrases them: the verdicts, directions and "within the
band" flags are computed by the code that builds the dict.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from functools import cache
from typing import Any

import jinja2

TEMPLATE = "sentences.md.j2"


def _finite(x: Any) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _fixed(x: Any, digits: int = 2) -> str:
    return f"{float(x):.{digits}f}" if _finite(x) else "n/a"


def _signed(x: Any, digits: int = 2) -> str:
    return f"{float(x):+.{digits}f}" if _finite(x) else "n/a"


def _pct(x: Any, digits: int = 0) -> str:
    return f"{100 * float(x):.{digits}f}%" if _finite(x) else "n/a"


def _general(x: Any) -> str:
    return f"{float(x):g}" if _finite(x) else "n/a"


def _count(x: Any) -> str:
    return f"{float(x):,.0f}" if _finite(x) else "n/a"


def _pm(delta: Any, se: Any) -> str:
    """A change with its standard error: "+0.20 (SE 0.03)", the SE left out when it is not known."""
    return _signed(delta) + (f" (SE {float(se):.2f})" if _finite(se) else "")


def join_and(items: Iterable[Any]) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    items = [str(i) for i in items]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1] if items else ""


def _span(values: Iterable[Any], digits: int = 2, pct: bool = False) -> str:
    """The range of ``values`` ("0.20-0.30"), one value when they agree at the shown digits."""
    vals = [float(v) for v in values if _finite(v)]
    if not vals:
        return "n/a"
    show = (lambda x: _pct(x)) if pct else (lambda x: _fixed(x, digits))
    lo, hi = show(min(vals)), show(max(vals))
    return lo if lo == hi else f"{lo}-{hi}"


def _ms(values: Iterable[Any]) -> str:
    return join_and(_general(v) for v in values) + " ms"


def _shown(x: Any, kind: str = "f") -> str:
    """``x`` as a table cell shows it: ``kind`` f (two decimals), pct or g; a pair as a range; None as nothing."""
    if x is None:
        return ""
    if isinstance(x, (tuple, list)):
        return "-".join(_shown(v, kind) for v in x)
    return {"f": _fixed, "pct": _pct, "g": _general}[kind](x)


def _plural(n: Any, word: str, many: str | None = None) -> str:
    return f"{int(n)} {word if int(n) == 1 else (many or word + 's')}"


@cache
def environment() -> jinja2.Environment:
    """The sentences' Jinja2 environment: Markdown out (no escaping; the HTML report escapes what it inserts),
    missing values an error, and the number filters every block uses."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("invland_lib.report", "templates"),
        autoescape=False,
        undefined=jinja2.StrictUndefined,
    )
    env.filters.update(
        f=_fixed, signed=_signed, pct=_pct, g=_general, count=_count, span=_span, ms=_ms, and_list=join_and
    )
    env.filters.update(plural=_plural, pm=_pm, bold=lambda x: f"**{x}**", code=lambda x: f"`{x}`")
    env.filters["shown"] = _shown
    env.filters["ep"] = lambda x: f"{float(x):.0f}" if _finite(x) else "never"  # an episode count, or never
    env.tests["finite"] = _finite
    return env


def topics() -> list[str]:
    """The template's blocks, one per topic."""
    return list(environment().get_template(TEMPLATE).blocks)


#: Between a block's paragraph and its table (a block with a table keeps the table's lines).
TABLE_MARK = "\n@@\n"


def sentence(topic: str, **values: Any) -> str:
    """Block ``topic`` of ``templates/sentences.md.j2`` rendered with ``values``, its whitespace
    folded to single spaces (a block is one paragraph or one Markdown list item). A block with a
    table (:data:`TABLE_MARK` after its paragraph) gives the paragraph, a blank line and the
    table's non-empty lines."""
    template = environment().get_template(TEMPLATE)
    if topic not in template.blocks:
        raise ValueError(f"no sentence topic {topic!r}; the template has {sorted(template.blocks)}")
    try:
        text = "".join(template.blocks[topic](template.new_context(values)))
    except jinja2.UndefinedError as err:
        raise ValueError(f"sentence {topic!r}: {err.message}") from None
    head, mark, table = text.partition(TABLE_MARK)
    paragraph = " ".join(head.split())
    if not mark:
        return paragraph
    rows = [" ".join(line.split()) for line in table.splitlines() if line.strip()]
    return paragraph + "\n\n" + "\n".join(rows) + "\n"


__all__ = ["TEMPLATE", "environment", "join_and", "sentence", "topics"]
