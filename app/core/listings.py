"""Lists on researchers' pages: cut into pages, and handed out as CSV files."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence

from fastapi.responses import Response


def csv_download(filename: str, fields: Sequence[str], rows: Iterable[Mapping[str, object]]) -> Response:
    """The rows as a CSV attachment, never cached (what it holds may be shown nowhere else)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(fields))
    writer.writeheader()
    writer.writerows(rows)
    headers = {"Content-Disposition": f'attachment; filename="{filename}"', "Cache-Control": "no-store"}
    return Response(buffer.getvalue(), media_type="text/csv; charset=utf-8", headers=headers)


def page_count(total: int, per_page: int) -> int:
    """How many pages ``total`` rows fill (one, when there are none)."""
    return max(1, -(-total // per_page))
