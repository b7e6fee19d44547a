"""``python -m studio train-motion``: train the RL motion agent, or validate its policy on a
design's people (``studio.users.train_motion``), as (JSON summary, text)."""

from __future__ import annotations

import sys
from pathlib import Path

from studio.design.design import load_design
from studio.errors import StudioError
from studio.users.rl_user import CARD_FILE, MODELS_DIR, POLICY_FILE
from studio.users.train_motion import (
    COMPETENT,
    DEFAULT_BC_STEPS,
    DEFAULT_PPO_STEPS,
    EVAL_TRIALS,
    FINETUNE_EPISODE_S,
    train,
    validate_design,
)


def cmd_train_motion(args) -> tuple[dict, str]:
    """``python -m studio train-motion``: (the JSON summary, its text)."""
    if getattr(args, "design", None) is not None:
        design = load_design(args.design)
        record = args.out is not None      # the served card (models/) is never rewritten unasked
        models = Path(args.out) if record else MODELS_DIR
        rows = validate_design(design, models, record=record)
        card = models / CARD_FILE
        text = [f"validated the policy of {models} on design {design.name!r} (cost-map "
                f"success, {EVAL_TRIALS} trial{'s' if EVAL_TRIALS != 1 else ''} per cell, mean "
                "action plus motor noise):"]
        text += [f"  {r['person']}: {r['arm']} arm, scale {r['scale']:.3f}: {r['success']:.0%}"
                 + ("" if r["success"] >= COMPETENT else
                    f" (below {COMPETENT:.0%}: the RL user refuses this body)") for r in rows]
        text.append(f"recorded in {card}: bodies at {COMPETENT:.0%} or more are served from "
                    "now on" if record else
                    f"not written: {card} is unchanged; add --out DIR to record these bodies in "
                    "DIR's card (a copy of the policy there; FATIGUE_STUDIO_MODELS=DIR serves it)")
        return {"design": design.ident(), "recorded_in": str(card) if record else None,
                "validated": [{k: v for k, v in r.items() if k != "cells"}
                              for r in rows]}, "\n".join(text)
    steps = args.steps if args.steps is not None else (None if args.resume else DEFAULT_PPO_STEPS)
    bc = getattr(args, "bc_steps", None)
    bc = DEFAULT_BC_STEPS if bc is None else bc
    if bc < 0:
        raise StudioError(f"--bc-steps {bc} is negative; expected 0 (no warm start) or more")
    episode_s = getattr(args, "episode_s", None) or FINETUNE_EPISODE_S
    if episode_s <= 0:
        raise StudioError(f"--episode-s {episode_s} is not positive")
    command = "python -m studio train-motion " + " ".join(sys.argv[2:]) if len(sys.argv) > 1 else ""
    out = Path(args.out or MODELS_DIR)
    card = train(out=out, ppo_steps=steps or 0, bc_steps=bc, seed=args.seed,
                 resume=args.resume, episode_s=episode_s, command=command.strip())
    payload = {"policy": str(out / POLICY_FILE), "mean_success": card["mean_success"],
               "per_cell_success": card["per_cell_success"],
               "success_definition": card["success_definition"],
               "mean_success_at_steps": card["mean_success_at_steps"],
               "training_steps": card["training_steps"], "wall_s": card["wall_s"]}
    ts = card["training_steps"]
    text = "\n".join([
        f"trained: {ts['bc']:,} behaviour-cloning + {ts['ppo']:,} PPO control steps in "
        f"{card['wall_s']['total']:.0f} s",
        f"shipped policy (from step {card['mean_success_at_steps']:,}): cost-map success "
        f"{card['mean_success']:.2f}, worst cell {min(card['per_cell_success']):.2f}",
        f"  ({card['success_definition']}; the learning curve's point at that step)",
        f"policy {out / POLICY_FILE}, card {out / CARD_FILE}, curve {out / 'learning_curve.png'}",
    ])
    return payload, text
