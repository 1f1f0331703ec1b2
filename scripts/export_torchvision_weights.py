#!/usr/bin/python3
"""Writes a torchvision ResNet's state dict in the form mvpose loads (model.backbone.weights).

The file is a plain dict of name -> tensor saved by torch.save in the zip format, which LibTorch
reads with torch::pickle_load. The classifier (fc.*) is dropped: mvpose's encoder ends at layer4.
Nothing is downloaded:
  * with --state-dict FILE, the weights come from that file (for example the ImageNet file in your
    own torchvision cache, ~/.cache/torch/hub/checkpoints/resnet152-394f9c45.pth);
  * without it, the network is randomly initialised with --seed (for tests; not ImageNet weights).

With --parity-out FILE it also writes a random input (--parity-batch x 3 x --parity-size^2) and
torchvision's eval-mode layer4 output for it, so that a C++ forward can be compared with it.

Usage: /usr/bin/python3 scripts/export_torchvision_weights.py --arch resnet152 \\
           --state-dict ~/.cache/torch/hub/checkpoints/resnet152-394f9c45.pth --out resnet152.pt
"""
import argparse
import os
import sys
import tempfile

import torch
import torchvision

ARCHS = ['resnet18', 'resnet34', 'resnet50', 'resnet101', 'resnet152']


def save_atomic(obj, path):
    """torch.save to a temporary file beside `path`, then rename: nothing half-written."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix='.tmp-', suffix='.pt')
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        torch.save(obj, tmp, _use_new_zipfile_serialization=True)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def trunk(model, x):
    """torchvision's forward up to layer4 (its classifier left out)."""
    x = model.maxpool(model.relu(model.bn1(model.conv1(x))))
    return model.layer4(model.layer3(model.layer2(model.layer1(x))))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--arch', required=True, choices=ARCHS)
    parser.add_argument('--out', required=True, help='state dict file to write')
    parser.add_argument('--state-dict', help='torchvision state dict file to read (no downloads)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random initialisation')
    parser.add_argument('--perturb-bn', action='store_true',
                        help='random BatchNorm statistics and affine terms (so that a parity '
                             'check exercises them; a fresh torchvision BatchNorm is the identity)')
    parser.add_argument('--parity-out', help='also write {input, output} of an eval-mode forward')
    parser.add_argument('--parity-size', type=int, default=64)
    parser.add_argument('--parity-batch', type=int, default=2)
    args = parser.parse_args()

    torch.manual_seed(args.seed)
    model = getattr(torchvision.models, args.arch)(weights=None)
    if args.state_dict:
        state = torch.load(args.state_dict, map_location='cpu')
        if isinstance(state, dict) and 'state_dict' in state:
            state = state['state_dict']
        model.load_state_dict(state, strict=True)
    if args.perturb_bn:
        with torch.no_grad():
            for module in model.modules():
                if isinstance(module, torch.nn.BatchNorm2d):
                    module.running_mean.normal_(0.0, 0.1)
                    module.running_var.uniform_(0.5, 1.5)
                    module.weight.uniform_(0.5, 1.5)
                    module.bias.normal_(0.0, 0.1)
                    module.num_batches_tracked.fill_(7)
    model.eval()
    # A plain dict (not an OrderedDict) of contiguous tensors, classifier dropped.
    weights = {name: tensor.detach().contiguous().clone()
               for name, tensor in model.state_dict().items() if not name.startswith('fc.')}
    save_atomic(weights, args.out)
    print(f'{args.out}: {args.arch}, {len(weights)} tensors, '
          f'{"from " + args.state_dict if args.state_dict else "random init, seed %d" % args.seed}'
          f'{", BatchNorm perturbed" if args.perturb_bn else ""}')

    if args.parity_out:
        x = torch.randn(args.parity_batch, 3, args.parity_size, args.parity_size)
        with torch.no_grad():
            y = trunk(model, x)
        save_atomic({'input': x.contiguous(), 'output': y.contiguous()}, args.parity_out)
        print(f'{args.parity_out}: input {list(x.shape)}, output {list(y.shape)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
