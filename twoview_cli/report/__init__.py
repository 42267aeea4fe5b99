"""PairResult -> the report: JSON (``json.py``), the text table (``text.py``) and the
self-contained HTML page (``html.py``), one module each."""

from .json import SCHEMA, build_report, to_json, versions
from .text import format_text

__all__ = ["SCHEMA", "build_report", "format_text", "to_json", "versions"]
