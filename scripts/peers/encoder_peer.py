#!/usr/bin/python3
"""Python peer of `mvpose bench model`'s encoder time: torchvision's ResNet trunk in eval mode.

The encoder as the field's Python reproductions run it: torchvision's resnet18..152 (random
weights; speed does not depend on them) up to layer4, its classifier left out, on Debian's
python3-torch (the LibTorch mvpose links), under torch.no_grad. Prints the median seconds of
`--repeats` forward passes of `--views` crops of `--size` px after one warm-up, as mvpose's
"encoder" line does for the same crops (scripts/peers/compare.sh runs both).

  /usr/bin/python3 scripts/peers/encoder_peer.py [--depth 18] [--size 256] [--views 4]
      [--threads 2] [--repeats 5]
"""
import argparse

import torch
import torchvision

from timing import median_seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--depth", type=int, default=18, choices=[18, 34, 50, 101, 152])
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    resnet = getattr(torchvision.models, f"resnet{args.depth}")().eval()
    trunk = torch.nn.Sequential(resnet.conv1, resnet.bn1, resnet.relu, resnet.maxpool,
                                resnet.layer1, resnet.layer2, resnet.layer3, resnet.layer4)
    crops = torch.randn(args.views, 3, args.size, args.size)
    with torch.no_grad():
        seconds = median_seconds(lambda: trunk(crops), args.repeats)
    print(f"python peer encoder: torchvision ResNet-{args.depth}, {args.views} x {args.size} px, "
          f"eval, {torch.get_num_threads()} threads, torch {torch.__version__}: "
          f"{seconds * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
