"""A Griffe extension for the docs build (``mkdocs.yml`` loads it): the package's docstrings
are numpydoc with some reStructuredText, which Markdown renders badly.  Rewrites, applied
to every object's docstring before it is parsed (the source stays as it is):

- doctest blocks (a run of lines starting with ``>>>`` and their output, up to a blank
  line) are fenced as ``pycon`` code, wherever they stand: outside an ``Examples`` section
  Markdown would read ``obs["robot_0"]["maps"]`` as a reference link (a strict-build error);
- Sphinx roles (``:class:`~a.b.C```, ``:mod:`a.b```, ``:meth:`text <target>```, ...)
  become inline code (``C``, ``a.b``, ``text``);
- reStructuredText simple tables (``====  ====`` borders) are fenced as text (Markdown would
  read the border under the header as a heading);
- outside the numpydoc sections that list names (Parameters, Returns, ...), a line followed
  by an indented block (``Agents`` / ``    robot_0 ...`` in the env's docstring) becomes a
  Markdown definition list (the ``def_list`` extension).
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(?:mod|class|func|meth|attr|data|obj|exc|const|ref|doc|term):`(~?)([^`]+)`")
_BORDER = re.compile(r"^\s*=+(\s+=+)+\s*$")
_UNDERLINE = re.compile(r"^\s*-{3,}\s*$")
_LISTING = {"parameters", "other parameters", "returns", "yields", "receives", "raises", "warns",
            "warnings", "attributes", "methods", "see also", "examples"}


def _role(m: re.Match) -> str:
    tilde, target = m.group(1), m.group(2).strip()
    if "<" in target and target.endswith(">"):          # :meth:`text <target>`
        return f"`{target.split('<', 1)[0].strip()}`"
    if tilde:
        target = target.rsplit(".", 1)[-1]
    return f"`{target}`"


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def rewrite(text: str) -> str:
    lines = _ROLE.sub(_role, text).split("\n")
    out: list[str] = []
    section = ""
    in_fence = False
    i = 0
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        stripped = line.strip()
        if stripped.startswith("```"):
            in_fence = not in_fence
            out.append(line)
            i += 1
            continue
        if in_fence:
            out.append(line)
            i += 1
            continue
        if stripped and _UNDERLINE.match(nxt):               # a numpydoc section header
            section = stripped.lower()
            out += [line, nxt]
            i += 2
            continue
        if stripped.startswith(">>>") or _BORDER.match(line):   # doctest or RST table: fence it
            pad = line[: _indent(line)]
            block = []
            while i < len(lines) and lines[i].strip():
                block.append(lines[i])
                i += 1
            if out and out[-1].strip():
                out.append("")
            out += [pad + ("```pycon" if stripped.startswith(">>>") else "```text"), *block, pad + "```"]
            continue
        if (section not in _LISTING and stripped and _indent(line) == 0
                and (not out or not out[-1].strip())
                and nxt.strip() and _indent(nxt) >= 4 and not stripped.endswith("::")):
            block = []
            j = i + 1
            while j < len(lines) and lines[j].strip() and _indent(lines[j]) >= 4:
                block.append(lines[j])
                j += 1
            base = min(_indent(b) for b in block)
            out.append(line)
            out.append(":   " + block[0][base:])
            out += ["    " + b[base:] for b in block[1:]]
            i = j
            continue
        out.append(line)
        i += 1
    return "\n".join(out)


class RstToMarkdown(griffe.Extension):
    """Rewrite each docstring as the module docstring says."""

    # on_instance (every Griffe release the docs extra allows) as each object is made;
    # on_object (newer releases) once the package is loaded.  The rewrite is idempotent.
    def on_instance(self, *, obj, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = rewrite(obj.docstring.value)

    on_object = on_instance
