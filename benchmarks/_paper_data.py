"""What the paper-grid benchmarks share: a scratch cache that links the paper-grid datasets of
an existing cache (nothing is simulated or copied), and the composed default config on it."""

from __future__ import annotations

import os
import platform
import shutil
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from dynobs.config import register_configs

CONF = Path(__file__).resolve().parent.parent / "conf"


def scratch_cache(cache: Path, out: Path) -> Path:
    """``out/cache`` (emptied first) with links to the Blasius learning and testing datasets of ``cache``."""
    shutil.rmtree(out, ignore_errors=True)
    (out / "cache" / "datasets").mkdir(parents=True)
    for d in (cache / "datasets").iterdir():
        if d.is_dir() and d.name.startswith(("blasius-learn-", "blasius-test-")):
            (out / "cache" / "datasets" / d.name).symlink_to(d.resolve())
    print(f"machine: {platform.node()}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}", flush=True)
    return out / "cache"


def paper_config(cache_dir: Path):
    """The default run's typed config (paper grid) with its cache at ``cache_dir``."""
    register_configs()
    with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
        dcfg = compose(config_name="config", overrides=[f"data.cache_dir={cache_dir}", "progress=false"])
    return OmegaConf.to_object(dcfg)
