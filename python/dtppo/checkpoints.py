"""Checkpoints, model configs and the converter (docs/PYTHON.md)."""

import json
import os

import numpy as np

from . import _core


def load_checkpoint(path):
    """A trainer checkpoint (safetensors), validated as ``dtppo eval`` validates it.

    Returns {"tensors": {name: numpy array}, "model": model config dict, "config": the stored training
    config (dict, None if absent), "decision_hz", "speed_limit", "action_mapping", "metadata": every
    metadata entry as text, "checksummed", "has_optimizer"}.
    """
    raw = _core.load_checkpoint(os.fspath(path))
    md = raw["metadata"]
    return {
        "tensors": raw["tensors"],
        "model": json.loads(md["model"]),
        "config": json.loads(md["config"]) if "config" in md else None,
        "decision_hz": float(md["decision_hz"]),
        "speed_limit": float(md["speed_limit"]),
        "action_mapping": md.get("action_mapping", "velocity_aviary"),
        "metadata": dict(md),
        "checksummed": raw["checksummed"],
        "has_optimizer": raw["has_optimizer"],
    }


def model_config(preset="quick", **fields):
    """A model config dict (docs/MODEL.md's table): a preset ("paper", "quick", "mcu") with fields set,
    e.g. model_config("quick", encoder="mlp", obs_dim=91). Validated by the trainer's rules."""
    cfg = json.loads(_core.model_preset(preset))
    for k, v in fields.items():
        if k not in cfg:
            raise ValueError(f"unknown model field '{k}' (fields: {', '.join(cfg)})")
        cfg[k] = v
    return json.loads(_core.model_config_json(json.dumps(cfg)))


def model_tensors(model):
    """[(name, shape)] of every tensor a checkpoint of this model config holds, in the trainer's order
    (the normaliser norm.mean / norm.var last)."""
    return [(n, tuple(s)) for n, s in _core.model_tensors(json.dumps(model))]


def save_checkpoint(path, tensors, model, decision_hz, speed_limit, action_mapping, config=None, extra=None):
    """Writes a trainer checkpoint (no optimizer state) that ``dtppo convert`` takes, from numpy arrays
    (any float dtype; stored as float32) named and shaped exactly as model_tensors(model) lists them.

    config: the training config as JSON text, a dict, or a ParallelEnv (its resolved config), stored so
    tools can check the sim a policy is flown in; extra: further metadata {str: str}.
    """
    if hasattr(config, "config_json"):
        config = config.config_json
    elif isinstance(config, dict):
        config = json.dumps(config)
    tensors = {k: np.asarray(v) for k, v in tensors.items()}
    _core.save_checkpoint(os.fspath(path), tensors, json.dumps(model), float(decision_hz), float(speed_limit),
                          str(action_mapping), config or "", dict(extra or {}))


def convert(checkpoint, output, dtype="f32", calib=None, weights="auto", budget=0.01, allow_over_budget=False):
    """``dtppo convert CHECKPOINT -o OUTPUT`` (blob output): f32, or fixed point with calibration data.
    Returns {"path", "bytes", "arena_bytes", "ignored", "action_max_err", "report", ...}."""
    return _core.convert(os.fspath(checkpoint), os.fspath(output), dtype, os.fspath(calib) if calib else "",
                         weights, float(budget), bool(allow_over_budget))
