"""``dynobs --help``: the groups a user chooses from, every key with its schema description."""

import subprocess
import sys
from dataclasses import dataclass, field

from dynobs.cli_help import docstring_attributes, field_descriptions, format_keys, visible_group


@dataclass
class _Inner:
    """``inner.*``.

    Attributes
    ----------
    a, b : float
        Two lengths. The second sentence is left out.
    c : str
        The ``name`` of :func:`numpy.sum`.
    d : int
    """

    a: float = 1.0
    b: float = 2.0
    c: str = "x"
    d: int = 3
    e: int = 4  #: from the comment, not the docstring
    f: str = "#: not a comment"


@dataclass
class _Outer:
    """The root."""

    inner: _Inner = field(default_factory=_Inner)
    #: the comment above
    #: on two lines
    g: list[int] = field(default_factory=lambda: [1, 2])
    h: int | None = None  #: trailing


def test_descriptions_come_from_field_comments_and_the_docstring():
    d = field_descriptions(_Inner)
    assert d["a"] == d["b"] == "Two lengths."
    assert d["c"] == "The name of numpy.sum."
    assert d["e"] == "from the comment, not the docstring"
    assert "d" not in d and "f" not in d  # no description; a '#:' inside a string is no comment
    assert field_descriptions(_Outer) == {"g": "the comment above on two lines", "h": "trailing"}


def test_an_attributes_section_ends_at_the_next_section():
    doc = "Title.\n\nAttributes\n----------\nx : int\n    The x.\n\nNotes\n-----\ny : int\n    Not a field.\n"
    assert docstring_attributes(doc) == {"x": "The x."}


def test_format_keys_gives_one_line_per_key_with_its_default_and_description():
    from omegaconf import OmegaConf

    text = format_keys(OmegaConf.structured(_Outer))
    lines = [line.split() for line in text.splitlines() if line.strip()]
    # top-level keys first, then each section after a blank line, in schema order
    assert [w[0] for w in lines] == ["g=[1,", "h=null", "inner.a=1.0", "inner.b=2.0", "inner.c=x", "inner.d=3",
                                     "inner.e=4", "inner.f=#:"]
    assert text.splitlines()[1].split() == ["h=null", "trailing"] and text.splitlines()[2] == ""
    assert text.splitlines()[6].split() == ["inner.d=3"]


def test_schema_and_hydra_groups_are_hidden():
    assert visible_group("solver") and visible_group("sweep")
    assert not visible_group("schema/solver") and not visible_group("hydra/launcher")


def test_help_lists_the_groups_and_describes_the_keys(compose_cfg, tmp_path):
    p = subprocess.run([sys.executable, "-m", "dynobs.run", "solver=ginzburg_landau", "--help"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    groups = {line.split(":")[0] for line in lines if ": " in line and not line.startswith(" ")}
    assert {"solver", "experiment", "sweep", "pod", "ident", "control"} <= groups
    assert not any(g.startswith(("schema", "hydra")) for g in groups)
    k = compose_cfg(["solver=ginzburg_landau"]).pod.k
    assert [f"pod.k={k}", "modes", "kept"] in [line.split()[:3] for line in lines]  # GL's k, the schema's text
    assert not list(tmp_path.iterdir())  # --help writes nothing
