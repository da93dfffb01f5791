"""Markdown of the generated docs: numbers with their errors, and the generated blocks of a page
(``<!-- generated:NAME -->`` ... ``<!-- /generated:NAME -->``) that analysis/study_docs.py
fills and checks."""
import math
import re

__all__ = ["pm", "fill", "hand_numbers"]


def pm(x, e, digits=2):
    """'x ± e' with ``digits`` significant figures on the error's scale; '–' for NaN."""
    if x is None or not math.isfinite(x):
        return "–"
    if e is None or not math.isfinite(e) or e <= 0:
        return f"{x:.4g}"
    decimals = max(0, digits - 1 - int(math.floor(math.log10(e))))
    decimals = min(decimals, 6)
    return f"{x:.{decimals}f} ± {e:.{decimals}f}"


def fill(text, name, body):
    """``text`` with the block ``name`` replaced by ``body``; ValueError if it has no block."""
    begin, end = f"<!-- generated:{name} -->", f"<!-- /generated:{name} -->"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise ValueError(f"no block {begin} ... {end}")
    return pattern.sub(lambda _: f"{begin}\n{body}\n{end}", text)


def hand_numbers(text):
    """Decimal numbers outside generated blocks and code of a markdown text (lines)."""
    text = re.sub(r"<!-- generated:([\w-]+) -->.*?<!-- /generated:\1 -->", "", text, flags=re.S)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)
    return [ln for ln in text.splitlines() if re.search(r"\d\.\d", ln)]
