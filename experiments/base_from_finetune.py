#!/usr/bin/env python3
"""Re-creates a pretrained checkpoint folder from a fine-tuned one (its frozen base).

A fine-tuned checkpoint's base.safetensors holds every non-adapter parameter, which fine-tuning
keeps frozen, so it is the pretrained base bit for bit; with the adapter dropped and the stage set
back to `pretrain` it can be given to `train finetune --base` again. runs/learned commits only the
fine-tuned checkpoints (the pretrained one is inside them), so this is how a new fine-tune reuses
the committed base without re-running pretraining.

usage: base_from_finetune.py FINETUNED_CHECKPOINT_DIR OUT_DIR
"""
import json, shutil, sys
from pathlib import Path

src, out = Path(sys.argv[1]), Path(sys.argv[2])
out.mkdir(parents=True, exist_ok=True)
for f in ["base.safetensors", "norm_stats.json", "tokenizer.json"]:
    shutil.copy2(src / f, out / f)
meta = json.loads((src / "checkpoint.json").read_text())
meta["stage"] = "pretrain"
meta["policy"]["adapter"] = None
meta["train"] = {"note": f"base of {src} (frozen during that fine-tune)"}
(out / "checkpoint.json").write_text(json.dumps(meta, indent=2))
print(out)
