"""An export folder and the user's overrides -> a ready Predictor (used by predict and deploy)."""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

from pickplace.errors import UserError
from pickplace.runtime.bundle import BundleError, load_bundle
from pickplace.runtime.predictor import Predictor


def predictor_from(cfg: Any) -> Predictor:
    """`cfg.weights` (an export folder), `cfg.threads`, and optional `extractor` / `workspace` /
    `reject` overrides; a missing or inconsistent export is a UserError naming the file."""
    if cfg.weights is None:
        raise UserError("weights=DIR (an export folder from pickplace.export) is required")
    try:
        bundle = load_bundle(cfg.weights, int(cfg.threads))
        ex = OmegaConf.to_container(cfg.extractor, resolve=True) if cfg.get("extractor") else None
        ws = OmegaConf.to_container(cfg.workspace, resolve=True) if cfg.get("workspace") else None
        rej = OmegaConf.to_container(cfg.reject, resolve=True) if cfg.get("reject") else None
        return Predictor(bundle, ex, ws, rej)
    except (BundleError, ValueError, TypeError) as e:
        raise UserError(str(e)) from None
