"""Loads a libmotion TorchScript file in Python as a user would (docs/export.md): its meta.json
read from the archive first, and for an int8 file the quantized engine it names selected
before torch.jit.load re-packs the weights. Shared by bench/export_bench.py and
bench/serve_bench.py."""
import json
import zipfile

import torch


def load(path):
    with zipfile.ZipFile(path) as z:
        meta = json.loads(z.read([n for n in z.namelist() if n.endswith("/extra/meta.json")][0]))
    engine = meta.get("quantization", {}).get("engine")
    if engine:
        torch.backends.quantized.engine = engine
    return torch.jit.load(path), meta
