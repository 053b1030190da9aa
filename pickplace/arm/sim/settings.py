"""The simulator's settings from the one place they live: the arm=sim config deploy composes
(configs/arm/sim.yaml with what it includes). The world, the physics and the bare controller
(`python -m pickplace.arm.sim` with nothing given) keep no defaults of their own."""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any

from pickplace import CONFIG_DIR


@cache
def sim_arm() -> dict[str, Any]:
    """`arm` as `python -m pickplace.deploy arm=sim` composes it (Hydra's Compose API)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=CONFIG_DIR, version_base="1.3"):
        cfg = compose("deploy", overrides=["arm=sim"])
    return OmegaConf.to_container(cfg.arm, resolve=True)


def world_settings(arm: Mapping[str, Any], protocol: str | None = None) -> dict[str, Any]:
    """The World's settings (limits, reach, home, wrist, timing, radii) from an arm config;
    the feed cap is the protocol's: ACL's SPEED 100 (settings.acl.max_speed), else sim.max_feed
    (a GRBL machine's max rate)."""
    lim, sim = arm["limits"], arm["sim"]
    acl = (protocol or arm["protocol"]) == "acl"
    return {
        "limits": (*lim["x"], *lim["y"], *lim["z"]),
        "reach": tuple(lim["reach"]) if lim.get("reach") is not None else None,
        "a_limits": tuple(lim["a"]) if lim.get("a") is not None else None,
        "home": tuple(arm["home"]),
        "time_scale": float(sim["time_scale"]), "homing_s": float(sim["homing_s"]),
        "max_feed": float(arm["settings"]["acl"]["max_speed"] if acl else sim["max_feed"]),
        "grip_radius": float(sim["grip_radius"]), "bin_radius": float(sim["bin_radius"]),
        "grip_z_tol": float(sim["grip_z_tol"]),
    }


def physics_settings(given: Mapping[str, Any] | None = None,
                     base: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The physics world's settings: `given` over `base` (the arm=sim config's sim.physics when
    none), the jaws merged key by key; a key the config does not have is a ValueError."""
    base = dict(base if base is not None else sim_arm()["sim"]["physics"])
    given = dict(given or {})
    unknown = set(given) - set(base)
    unknown |= {f"jaws.{k}" for k in set(given.get("jaws") or {}) - set(base["jaws"])}
    if unknown:
        raise ValueError(f"unknown physics setting(s): {', '.join(sorted(unknown))}")
    jaws = {**base["jaws"], **(given.pop("jaws", None) or {})}
    return {**base, **given, "jaws": jaws}
