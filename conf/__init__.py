"""The Hydra configs, installed as the package ``dynobs.conf`` (Hydra's ``pkg://dynobs.conf``).

The directory stays at the top of the source tree; the build maps it into the package
(``setup.py``). ``sweep/`` is the top-level ``sweeps/`` directory (a link here).
"""
