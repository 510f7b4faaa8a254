"""Build details that ``pyproject.toml`` cannot state: the configs ship inside the package.

``conf/`` and ``sweeps/`` stay at the top of the source tree; the build installs them as
the package ``dynobs.conf`` (one namespace subpackage per config group, ``sweeps/`` as the
group ``dynobs.conf.sweep``), so the app finds them through Hydra's ``pkg://dynobs.conf``
in a wheel and in an editable install alike. In the source tree ``conf/sweep`` is a link
to ``../sweeps``, which is what an editable install reads.
"""

from setuptools import find_namespace_packages, find_packages, setup

GROUPS = ["dynobs.conf." + g for g in find_namespace_packages(where="conf") if g.split(".")[0] != "sweep"]

setup(
    packages=[*find_packages(include=["dynobs", "dynobs.*"]), "dynobs.conf", *GROUPS, "dynobs.conf.sweep",
              "hydra_plugins.dynobs_sweeper"],  # the sweeper (Hydra finds plugins in that namespace only)
    package_dir={"dynobs.conf": "conf", "dynobs.conf.sweep": "sweeps"},
    include_package_data=False,  # the yaml files below, nothing else
    package_data={"dynobs.conf": ["*.yaml"], **{g: ["*.yaml"] for g in [*GROUPS, "dynobs.conf.sweep"]}},
)
