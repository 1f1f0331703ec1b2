#!/usr/bin/python3
"""Writes a 2D pose network's weights ("simple baselines" pose_resnet) in the form mvpose loads.

The field's multi-view methods start from a pose_resnet trained for 2D joints (Xiao et al. 2018;
the algebraic-triangulation peer's pose_resnet_*.pth). Those files are whatever torch.save wrote
at the time: often the legacy (non-zip) format LibTorch cannot read, a dict nested under
'state_dict', names under `module.` (DataParallel) and `backbone.` (a wrapping model). This
script reads such a file with Python's torch.load and writes a flat dict of name -> tensor in
the zip format, with the names as they were: mvpose itself maps them (lib/models/pretrained.h)
and reports which tensors it used, renamed and left out. Point model.backbone.weights at the
output; set model.decoder.pretrained: true to take its decoder (deconv_layers, final_layer) too.

Usage: /usr/bin/python3 scripts/export_pose_resnet_weights.py --checkpoint pose_resnet.pth \\
           --out pose_resnet.pt
"""
import argparse
import sys

import torch

from export_torchvision_weights import save_atomic


def state_dict_of(loaded, path):
    """The dict of tensors inside what torch.load returned (a state dict, a training checkpoint
    holding one under 'state_dict' or 'model', or a whole module)."""
    if isinstance(loaded, torch.nn.Module):
        return loaded.state_dict()
    for key in ('state_dict', 'model'):
        if isinstance(loaded, dict) and isinstance(loaded.get(key), dict):
            return loaded[key]
    if isinstance(loaded, dict) and loaded and all(torch.is_tensor(v) for v in loaded.values()):
        return loaded
    sys.exit(f'error: {path}: no dict of tensors in it (looked at the file itself, '
             f"'state_dict' and 'model')")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--checkpoint', required=True, help='pose_resnet weights (.pth, .pth.tar)')
    parser.add_argument('--out', required=True, help='file to write for model.backbone.weights')
    args = parser.parse_args()
    try:
        loaded = torch.load(args.checkpoint, map_location='cpu')
    except Exception as error:  # torch.load raises several kinds for a file it cannot read
        sys.exit(f'error: {args.checkpoint}: torch.load cannot read it ({error})')
    weights = {name: tensor.detach().contiguous().clone()
               for name, tensor in state_dict_of(loaded, args.checkpoint).items()
               if torch.is_tensor(tensor)}
    decoder = [name for name in weights if 'deconv_layers.' in name or 'final_layer.' in name]
    if not decoder:
        sys.exit(f'error: {args.checkpoint}: no deconv_layers.* or final_layer.* tensors: not a '
                 'pose_resnet (for a torchvision classifier use export_torchvision_weights.py)')
    save_atomic(weights, args.out)
    print(f'{args.out}: {len(weights)} tensors from {args.checkpoint}, {len(decoder)} of them '
          'the decoder\'s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
