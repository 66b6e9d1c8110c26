"""Generated sections of README.md: the text between a begin and an end marker is replaced by
a command's output (e.g. `tools/flexarm compare --readme`). A section that does not exist yet
is created, under its heading, just before the heading that follows a named section.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import FlexarmError


def rewrite_section(path: Path, begin: str, end: str, body: str, heading: str, after: str) -> None:
    """Puts begin + body + end between the markers of path; without markers, a new section
    `heading` holding them goes before the first "## " heading after the one starting `after`."""
    text = path.read_text(encoding="utf-8")
    block = f"{begin}\n{body.rstrip()}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        lines = text.splitlines(keepends=True)
        start = next((i for i, ln in enumerate(lines) if ln.startswith(after)), None)
        if start is None:
            raise FlexarmError(f"{path}: neither the markers {begin!r} nor a section {after!r} to put them after")
        nxt = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        new = f"{heading}\n\n{block}\n\n"
        text = "".join(lines[:nxt]) + ("" if not lines[:nxt] or lines[nxt - 1].strip() == "" else "\n") + new + \
            "".join(lines[nxt:])
    path.write_text(text, encoding="utf-8")
