"""``dynobs --help``: the config groups a user chooses from and every key with its description.

The descriptions are read from the schema dataclasses' source, so the help never drifts from
the schema: a field's ``#:`` comment (at the end of its line, or the ``#:`` lines just above
it), else the first sentence of its entry in the class docstring's numpydoc ``Attributes``
(or ``Parameters``) section. Internal groups (the ``schema/`` structured configs, Hydra's
own) are not listed.

Hydra 1.3 (pinned) renders ``--help`` in ``Hydra.get_help`` from ``hydra.help.template``;
:func:`install` replaces that method so the template's ``$APP_CONFIG_GROUPS`` lists only
the :func:`visible_group` groups and ``$CONFIG`` becomes :func:`format_keys`.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import inspect
import io
import re
import string
import textwrap
import tokenize
from collections.abc import Callable, Iterator
from typing import Any

#: config groups not offered to the user: Hydra's own and the registered schemas
HIDDEN_GROUPS = ("hydra", "schema")
#: a default longer than this is cut (with "...") so that each key keeps one line
MAX_DEFAULT = 40
#: a description longer than this is cut (with "...")
MAX_DESCRIPTION = 110
#: width of the ``key=default`` column (a longer one pushes its description right)
KEY_COLUMN = 34


@functools.lru_cache(maxsize=None)
def field_descriptions(cls: type) -> dict[str, str]:
    """Field name -> its description, for a dataclass and its bases (empty if no source).

    Parameters
    ----------
    cls : type
        A dataclass.

    Returns
    -------
    dict
        Only the described fields: the ``#:`` comment (several ``#:`` lines above a field
        joined by spaces), else the first sentence of the docstring's entry.
    """
    out: dict[str, str] = {}
    for klass in reversed([k for k in cls.__mro__ if dataclasses.is_dataclass(k)]):
        out.update(docstring_attributes(klass.__dict__.get("__doc__") or ""))
        try:
            source = textwrap.dedent(inspect.getsource(klass))
        except (OSError, TypeError):
            continue
        comments = _doc_comments(source)
        body = ast.parse(source).body[0]
        for node in getattr(body, "body", []):
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                text = _comment_of(node, comments)
                if text:
                    out[node.target.id] = text
    return out


def docstring_attributes(doc: str) -> dict[str, str]:
    """Name -> first sentence of its entry in a numpydoc ``Attributes``/``Parameters`` section.

    An entry ``a, b : float`` describes both names; reST markup (````x````, ``:func:`f```)
    is dropped.
    """
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, str] = {}
    inside = False
    names: list[str] = []
    text: list[str] = []

    def close() -> None:
        plain = re.sub(r":\w+:`([^`]*)`", r"\1", " ".join(text)).replace("``", "")
        sentence = re.split(r"(?<=\.)\s+(?=[A-Z])", plain)[0].strip()
        for name in names:
            if sentence:
                out[name] = sentence

    for i, line in enumerate(lines):
        underline = i + 1 < len(lines) and set(lines[i + 1].strip()) == {"-"}
        if underline:  # a section header
            close()
            names, text = [], []
            inside = line.strip() in ("Attributes", "Parameters")
            continue
        if not inside or set(line.strip()) == {"-"}:
            continue
        if line and not line[0].isspace():  # an entry: "name[, name] : type"
            close()
            names = [n.strip() for n in line.split(":")[0].split(",") if n.strip().isidentifier()]
            text = []
        elif line.strip():
            text.append(line.strip())
    close()
    return out


def _doc_comments(source: str) -> dict[int, tuple[str, bool]]:
    """Line number -> (text of its ``#:`` comment, whether the comment is the whole line)."""
    found: dict[int, tuple[str, bool]] = {}
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type == tokenize.COMMENT and tok.string.startswith("#:"):
            whole = not tok.line[: tok.start[1]].strip()
            found[tok.start[0]] = (tok.string[2:].strip(), whole)
    return found


def _comment_of(node: ast.AnnAssign, comments: dict[int, tuple[str, bool]]) -> str:
    """The ``#:`` comment closing the field's statement, else the ``#:`` lines right above it."""
    for line in range(node.end_lineno or node.lineno, node.lineno - 1, -1):
        if line in comments and not comments[line][1]:
            return comments[line][0]
    above: list[str] = []
    line = node.lineno - 1
    while line in comments and comments[line][1]:
        above.insert(0, comments[line][0])
        line -= 1
    return " ".join(above)


def iter_keys(cfg: Any, prefix: str = "", *, resolve: bool = False) -> Iterator[tuple[str, Any, str]]:
    """(dotted key, default, description) of every leaf of a composed config, in schema order.

    A nested structured config is descended into; lists and dicts of values are leaves.
    Interpolations are shown as written unless ``resolve`` (``--help --resolve``).
    """
    from omegaconf import DictConfig, OmegaConf

    node_type = OmegaConf.get_type(cfg)
    described = field_descriptions(node_type) if dataclasses.is_dataclass(node_type) else {}
    for key in cfg.keys():
        child = cfg._get_node(key)
        name = f"{prefix}{key}"
        if isinstance(child, DictConfig) and dataclasses.is_dataclass(OmegaConf.get_type(child)):
            yield from iter_keys(child, f"{name}.", resolve=resolve)
            continue
        if resolve:
            value: Any = cfg[key]
            value = OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value
        elif OmegaConf.is_config(child) and not OmegaConf.is_interpolation(cfg, key):
            value = OmegaConf.to_container(child, resolve=False)
        else:
            value = child._value()
        yield name, value, described.get(str(key), "")


def _text(value: Any) -> str:
    """A default as one would type it on the command line (YAML flow style), cut to one line."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, dict):
        text = "{" + ", ".join(f"{k}: {_text(v)}" for k, v in value.items()) + "}"
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_text(v) for v in value) + "]"
    else:
        text = str(value)
    return text if len(text) <= MAX_DEFAULT else text[: MAX_DEFAULT - 3] + "..."


def format_keys(cfg: Any, *, resolve: bool = False) -> str:
    """One line per key: ``key=default`` then its description, sections apart by a blank line."""
    rows = [(f"{k}={_text(v)}", d, k.split(".")[0] if "." in k else "") for k, v, d in iter_keys(cfg, resolve=resolve)]
    width = min(max((len(r[0]) for r in rows), default=0), KEY_COLUMN)
    lines: list[str] = []
    section = None
    for assign, desc, top in sorted(rows, key=lambda r: r[2] != ""):  # top-level keys first, order kept
        if top != section and lines:
            lines.append("")
        section = top
        desc = desc if len(desc) <= MAX_DESCRIPTION else desc[: MAX_DESCRIPTION - 3] + "..."
        lines.append(f"  {assign:<{width}}  {desc}".rstrip())
    return "\n".join(lines)


def visible_group(group: str) -> bool:
    """True for a config group the user chooses from (not Hydra's, not the schemas)."""
    return group.split("/")[0] not in HIDDEN_GROUPS


def get_help(self: Any, help_cfg: Any, cfg: Any, args_parser: Any, resolve: bool) -> str:
    """``Hydra.get_help`` with the visible groups and the described keys."""
    return string.Template(help_cfg.template).substitute(
        FLAGS_HELP=self.format_args_help(args_parser),
        HYDRA_CONFIG_GROUPS=self.format_config_groups(lambda g: g.split("/")[0] == "hydra"),
        APP_CONFIG_GROUPS=self.format_config_groups(visible_group),
        CONFIG=format_keys(cfg, resolve=resolve),
    )


def install(hydra_class: type | None = None) -> Callable[..., str]:
    """Make Hydra's ``--help`` render :func:`get_help`; returns the method it replaced."""
    if hydra_class is None:
        from hydra._internal.hydra import Hydra as hydra_class
    original = hydra_class.get_help
    hydra_class.get_help = get_help
    return original
