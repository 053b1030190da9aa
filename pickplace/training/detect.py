"""`task=detect`: train heatnet on whole frames, validate on held-out capture runs, pick thresholds.

A plain loop (nanoGPT): AdamW with warm-up and cosine decay over `optim.steps` batches of random
augmented crops; every `val_every` steps the net runs on the held-out frames whole, through the same
decoder and scoring as deployment (`runtime/detector.py`, `evaluation/`), and TensorBoard gets the
losses, found, whole-system accuracy, per-class precision and one frame's heatmaps. At the end each
class's peak threshold is chosen on the held-out frames (the F1 of the class on the frames that
label it, the other class fixed), so the export carries thresholds chosen on frames it never
trained on; with no held-out frames the thresholds stay at `detect.threshold`.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from pickplace.data.yolo import read_data_yaml
from pickplace.detections import OTHER
from pickplace.errors import UserError
from pickplace.evaluation.load import evaluate_split
from pickplace.evaluation.score import Evaluation, per_class, ratio
from pickplace.models import build
from pickplace.models.heatnet import HeatNet, focal_loss, reg_loss
from pickplace.runtime.detector import heat_channels, net_input, records
from pickplace.training import checkpoint, distributed
from pickplace.training.data import holdout_file
from pickplace.training.detect_data import DetectFrame, batch, load_frames
from pickplace.training.kfold import device_of
from pickplace.vision.locate import WorkspaceSpec

GRID = np.round(np.arange(0.05, 0.95, 0.05), 2)  # candidate peak thresholds


def detect_arch(cfg: DictConfig, n_channels: int) -> dict:
    """heatnet's network (`models.build`) for this config: what model.pt records."""
    return {"name": "heatnet", "n_out": n_channels, "channels": list(cfg.model.channels),
            "blocks": int(cfg.model.blocks)}


def make_net(cfg: DictConfig, n_classes: int) -> HeatNet:
    return build(detect_arch(cfg, n_classes))


ARCH = ("channels", "blocks", "px_per_cm")  # what a run to start from must share with this one


def start_from(cfg: DictConfig, net: HeatNet, channels: list[str]) -> str:
    """task.init: the weights of a trained heatnet run (its folder or model.pt) into `net`.
    Each heat channel it has keeps its weights; a new one (a class taught now) starts from its
    OTHER channel (task.init_new=other) or as a fresh head starts (fresh).
    Returns the line that says so."""
    ck = checkpoint.load(cfg.task.init, "task.init", "give a task=detect run folder")
    p = checkpoint.path_of(cfg.task.init)
    if ck["task"] != "detect":
        raise UserError(f"task.init={p}: not a task=detect run (heatnet) checkpoint")
    was = (ck.get("config") or {}).get("model") or {}
    for k in ARCH:
        if was.get(k) != OmegaConf.to_container(cfg.model, resolve=True).get(k):
            raise UserError(f"task.init={p}: its model.{k}={was.get(k)} but this run's is "
                            f"{cfg.model[k]}; train with the same model settings")
    old, sd = list(ck.get("channels", ck.get("classes", []))), dict(ck.get("state_dict", {}))
    if "head.weight" not in sd:
        raise UserError(f"task.init={p}: a checkpoint without heatnet's weights")
    k_old, k = len(old), len(channels)
    w, b = net.head.weight.detach().clone(), net.head.bias.detach().clone()
    # a new class starts from the OTHER channel where it had one (the new part was "neither
    # class" to it), else as a fresh head starts (the prior)
    like = OTHER if cfg.task.init_new == "other" and OTHER in old else None
    for i, c in enumerate(channels):
        if c in old or like is not None:
            j = old.index(c if c in old else like)
            w[i], b[i] = sd["head.weight"][j], sd["head.bias"][j]
    w[k:], b[k:] = sd["head.weight"][k_old:], sd["head.bias"][k_old:]
    sd["head.weight"], sd["head.bias"] = w, b
    try:
        net.load_state_dict(sd)
    except RuntimeError as e:  # a layer of another shape: not this run's architecture
        raise UserError(f"task.init={p}: its weights do not fit this model "
                        f"({str(e).splitlines()[-1].strip()})") from None
    new = [c for c in channels if c not in old]
    gone = [c for c in old if c not in channels]
    return (f"detect: starting from {p} (channels {', '.join(old)})"
            + (f"; new: {', '.join(new)}" + (f" (from {like})" if like else " (fresh)")
               if new else "")
            + (f"; dropped: {', '.join(gone)}" if gone else ""))


def infer(net: HeatNet, frames: list[DetectFrame], dev: torch.device) -> list[tuple]:
    """(heat, reg) numpy outputs of each whole frame, in eval mode."""
    net.eval()
    out = []
    with torch.no_grad():
        for f in frames:
            z, reg = net(torch.from_numpy(net_input(f.image)).to(dev))
            out.append((torch.sigmoid(z)[0].cpu().numpy(), reg[0].cpu().numpy()))
    net.train()
    return out


def _channels(classes: list[str], outs) -> list[str]:
    """The heat channels of these outputs: the classes, and OTHER when there is one more."""
    return heat_channels(list(classes), outs[0][0].shape[0] > len(classes)) if outs else classes


def _records(frames, outs, classes, thr, ppcm_net) -> list[dict]:
    recs = []
    for f, (heat, reg) in zip(frames, outs, strict=True):
        h, w = f.shape
        ws = WorkspaceSpec(px_per_cm=ppcm_net / f.scale)
        # the actual resize ratios per axis, as deployment divides by them
        scale = (f.image.shape[1] / w, f.image.shape[0] / h)
        dets = records(heat, reg, _channels(classes, outs), thr, scale, (h, w, 3), ws)
        recs.append({"image": f.name, "width": w, "height": h, "detections": dets})
    return recs


def score(frames: list[DetectFrame], outs, classes, thr, ppcm_net) -> dict[str, Any]:
    """metrics of the held-out frames at per-channel thresholds `thr` (the classes', then
    OTHER's), as `evaluate` computes them over all their datasets: found, whole system and per
    class precision / recall."""
    groups = defaultdict(list)
    for i, f in enumerate(frames):
        groups[(f.root, f.split)].append(i)
    scenes = []
    for (root, split), idx in groups.items():
        recs = _records([frames[i] for i in idx], [outs[i] for i in idx], classes, thr, ppcm_net)
        # Each frame scores the classes it labels exhaustively, as the training masks them.
        lab = {frames[i].name: [c for c, k in zip(classes, frames[i].labelled[:len(classes)],
                                                  strict=True) if k]
               for i in idx}
        # An audited set is scored on its audit, the labels it trained on (and the thresholds
        # are chosen on them), not on the labels as shipped.
        # A dataset scores the classes it names (one that never named DIODE has none to score).
        names = read_data_yaml(root)["names"]  # a list
        own = [c for c in classes if c in names]
        if not own:  # a held-out set of none of the classes scores nothing
            continue
        lab = {k: [c for c in v if c in own] for k, v in lab.items()}
        scenes += evaluate_split(recs, root, split, own, "prefix", lab, only=set(lab),
                                 audit=frames[idx[0]].audit).scenes
    objects = sum(x.objects for x in scenes)
    pc = per_class(Evaluation(scenes, list(classes), "prefix"))
    return {
        "objects": objects, "found": ratio(sum(x.found for x in scenes), objects),
        "whole_system": ratio(sum(x.tp + x.tn for x in scenes), objects),
        "detections_per_frame": ratio(sum(x.detections for x in scenes), len(frames)),
        "per_class": {c: {k: p[k] for k in ("precision", "recall", "objects")}
                      for c, p in pc.items()},
    }


def choose_thresholds(frames, outs, classes, start: float, ppcm_net) -> np.ndarray:
    """Per class the grid threshold of the best F1 of that class, the others held fixed; an
    OTHER channel keeps `start` (no frame scores OTHER: it is never a pick)."""
    thr = np.full(len(_channels(classes, outs)), start, np.float32)
    for k, c in enumerate(classes):
        best = (0.0, start)  # no grid value better than nothing found: keep the start
        for t in GRID:
            thr[k] = t
            p = score(frames, outs, classes, thr, ppcm_net)["per_class"][c]
            pr, rc = p["precision"], p["recall"]
            f1 = 0.0 if not (pr + rc > 0) else 2 * pr * rc / (pr + rc)
            if f1 > best[0]:
                best = (f1, float(t))
        thr[k] = best[1]
    return thr


def _heat_image(heat: np.ndarray) -> np.ndarray:
    """(K, h, w) heat -> a (3, h, w) picture: CAP red, RES blue, as the annotated frames, and
    the OTHER channel (the last of three) green."""
    pic = np.zeros((3,) + heat.shape[1:], np.float32)
    for k, rgb in zip(range(len(heat)), (0, 2, 1), strict=False):
        pic[rgb] = heat[k]
    return pic


def _lr(cfg: DictConfig, step: int) -> float:
    o = cfg.optim
    warm = int(o.warmup)
    if step < warm:
        return float(o.lr) * (step + 1) / warm
    t = (step - warm) / max(1, int(o.steps) - warm)
    return float(o.lr) * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * t)))


def train_detector(cfg: DictConfig, writer=None, log=print) -> dict[str, Any]:
    """Train; returns the checkpoint dict (state_dict, thresholds, metrics, config)."""
    if cfg.model.name != "heatnet":
        raise UserError(f"task=detect trains model=heatnet, not model={cfg.model.name}")
    classes = list(cfg.data.classes)
    channels = heat_channels(classes, bool(cfg.model.other))
    t0 = time.perf_counter()
    rank, world, _ = distributed.ranks()
    frames, held = load_frames(cfg) if rank == 0 else load_frames(cfg, log=None)
    if not frames:
        raise UserError(f"data={cfg.data.name}: no training frames")
    # task.init_seed varies the weights and crops alone: the held-out runs follow `seed`
    init = int(cfg.seed if cfg.task.init_seed is None else cfg.task.init_seed)
    torch.manual_seed(init)  # the same initial weights on every rank
    rng = np.random.default_rng(init + rank)  # each rank its own crops
    dev = device_of(cfg)
    if world > 1:
        dev = distributed.start(dev)
        held = held if rank == 0 else []  # rank 0 validates and picks the thresholds
    net = make_net(cfg, len(channels))
    if cfg.task.get("init"):
        line = start_from(cfg, net, channels)
        if rank == 0:
            log(line)
    net = net.to(dev)
    model = distributed.wrap(net, dev) if world > 1 else net
    o, a, dcfg = cfg.optim, cfg.task.augment, cfg.task
    opt = torch.optim.AdamW(net.parameters(), lr=float(o.lr), weight_decay=float(o.weight_decay))
    # Mixed precision on a GPU only (task.amp): bf16 where the card has it, else fp16 with loss
    # scaling; the losses themselves are taken in float32.
    amp = bool(dcfg.amp) and dev.type == "cuda"
    half = torch.bfloat16 if amp and torch.cuda.is_bf16_supported() else torch.float16
    scaler = torch.amp.GradScaler("cuda", enabled=amp and half == torch.float16)
    by_set: dict[str, list[int]] = defaultdict(list)
    for i, f in enumerate(frames):
        by_set[f.set].append(i)
    w = {k: float(v) for k, v in dcfg.loss_weights.items()}
    ppcm = float(cfg.model.px_per_cm)
    thr0 = np.full(len(channels), float(dcfg.threshold), np.float32)
    history = []
    for step in range(int(o.steps)):
        for g in opt.param_groups:
            g["lr"] = _lr(cfg, step)
        b = batch(rng, frames, by_set, int(o.batch), int(dcfg.crop), a, len(channels),
                  float(dcfg.peak_spread))
        t = {k: torch.from_numpy(v).to(dev) for k, v in b.items()}
        with torch.autocast(dev.type, dtype=half, enabled=amp):
            z, reg = model(t["x"])
        z, reg = z.float(), reg.float()
        losses = {"heat": focal_loss(z, t["heat"], t["channel_mask"], t["keep"]),
                  **reg_loss(reg, t["reg"], t["reg_mask"], t["angle_mask"])}
        loss = sum(w[k] * v for k, v in losses.items())
        if not torch.isfinite(loss):
            raise UserError(f"task=detect: the loss is {float(loss)} at step {step}; "
                            "try a lower optim.lr")  # the user's setting, not our bug
        opt.zero_grad(set_to_none=True)
        scaler.scale(loss).backward()
        scaler.step(opt)
        scaler.update()
        done = step + 1  # steps taken: val_every=5 validates after 5, 10, ... of them
        last = done == int(o.steps)
        if writer is not None and (step % int(cfg.log_every) == 0 or last):
            writer.add_scalar("loss/total", loss.item(), step)
            for k, v in losses.items():
                writer.add_scalar(f"loss/{k}", v.item(), step)
            writer.add_scalar("lr", opt.param_groups[0]["lr"], step)
        due = done % int(dcfg.val_every) == 0 or last
        if held and due:
            outs = infer(net, held, dev)
            m = score(held, outs, classes, thr0, ppcm)
            history.append({"step": done, "loss": loss.item(), **m})
            log(f"detect: step {done}/{o.steps} loss {loss.item():.3f} held-out found "
                f"{100 * m['found']:.1f} %, whole system {100 * m['whole_system']:.1f} %, "
                + ", ".join(f"{c} precision {100 * p['precision']:.1f} %"
                            for c, p in m["per_class"].items()))
            if writer is not None:
                writer.add_scalar("val/found", m["found"], done)
                writer.add_scalar("val/whole_system", m["whole_system"], done)
                for c, p in m["per_class"].items():
                    writer.add_scalar(f"val/precision_{c}", p["precision"], done)
                writer.add_image("val/heat", _heat_image(outs[0][0]), done)
        elif due:
            log(f"detect: step {done}/{o.steps} loss {loss.item():.3f}")
    seconds = time.perf_counter() - t0
    if world > 1:
        distributed.sync_buffers(net)
    thr, held_m = thr0, None
    if held:
        outs = infer(net, held, dev)
        thr = choose_thresholds(held, outs, classes, float(dcfg.threshold), ppcm)
        held_m = score(held, outs, classes, thr, ppcm)
    ck_cfg = OmegaConf.to_container(cfg, resolve=True)
    net = net.cpu().eval()
    return {
        "task": "detect",
        "arch": detect_arch(cfg, len(channels)),
        "model": "heatnet",
        "state_dict": net.state_dict(),
        "classes": classes,
        "channels": channels,
        "config": ck_cfg,
        "px_per_cm": ppcm,
        "thresholds": {c: float(v) for c, v in zip(channels, thr, strict=True)},
        "metrics": {"task": "detect", "train_seconds": seconds, "steps": int(o.steps),
                    "frames": {"train": len(frames), "held_out": len(held)},
                    "held_out_names": sorted(f"{f.set}/{f.name}" for f in held),
                    "held_out": held_m, "history": history,
                    "thresholds": {c: float(v) for c, v in zip(channels, thr, strict=True)},
                    "device": str(dev), "processes": world},
    }


def save(run_dir: Path, ck: dict) -> None:
    """Each set's held-out frames (holdout.txt, or holdout_<set>.txt in a mix, for predict and
    evaluate only=), model.pt, then metrics.json (last: its presence means finished)."""
    import json

    from pickplace.atomic import write_file

    held: dict[str, list[str]] = defaultdict(list)
    for n in ck["metrics"]["held_out_names"]:  # "set/name"
        k, name = n.split("/", 1)
        held[k].append(name)
    for k, names in held.items():
        write_file(run_dir / holdout_file(k),
                   "".join(n + "\n" for n in names).encode())

    checkpoint.save(checkpoint.path_of(run_dir), ck)
    m = {**ck["metrics"], "classes": ck["classes"], "thresholds": ck["thresholds"],
         "config": ck["config"]}
    write_file(run_dir / "metrics.json", (json.dumps(m, indent=1, default=float) + "\n").encode())


def fit_and_save(cfg: DictConfig, run_dir: Path) -> dict:
    """The train entry point's task=detect: train with TensorBoard into `run_dir`, save there."""
    from torch.utils.tensorboard import SummaryWriter

    rank, world, _ = distributed.ranks()
    if rank > 0:  # under torchrun only rank 0 logs and saves; the others train beside it
        ck = train_detector(cfg, None, log=lambda *_: None)
    else:
        with SummaryWriter(str(run_dir)) as tb:
            ck = train_detector(cfg, tb)
        save(run_dir, ck)
    if world > 1:
        net = checkpoint.network(ck)
        print(f"train: rank {rank} of {world}: weights {distributed.digest(net)}", flush=True)
        distributed.finish()
    return ck


def run_task(cfg: DictConfig, run_dir: Path, finished: bool) -> float:
    """The train entry point's task=detect: skip a finished run (rank 0's word under torchrun),
    else train, save and say what it reached. Returns the held-out found share."""
    import json

    rank, world, _ = distributed.ranks()
    if world > 1:  # the other ranks run in scratch folders: rank 0's run folder decides
        distributed.start(device_of(cfg))
        finished = distributed.from_rank0(finished)
    if finished:
        if world > 1:
            distributed.finish()
        m = json.loads((run_dir / "metrics.json").read_text()) if rank == 0 else {}
        found = (m.get("held_out") or {}).get("found", 0.0)
        if rank == 0:
            print(f"train: {run_dir} already finished (held-out found {100 * found:.1f} %), "
                  "skipped")
        return found
    ck = fit_and_save(cfg, run_dir)
    m, held = ck["metrics"], ck["metrics"]["held_out"]
    if rank > 0:
        return 0.0
    got = (f"held-out found {100 * held['found']:.1f} %, whole system "
           f"{100 * held['whole_system']:.1f} %, thresholds " + ", ".join(
               f"{c} {v:.2f}" for c, v in ck["thresholds"].items())) if held else "nothing held out"
    on = f"{world} processes on {m['device']}" if world > 1 else m["device"]
    print(f"train: {cfg.data.name} heatnet {m['steps']} steps in {m['train_seconds']:.0f} s on "
          f"{on}: {got} -> {run_dir}")
    return held["found"] if held else 0.0
