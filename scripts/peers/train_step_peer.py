#!/usr/bin/python3
"""Python peer of `mvpose bench train`: one training step of the paper's baseline network.

The network as the field's Python reproductions build it, on Debian's python3-torch (the LibTorch
mvpose links): a torchvision ResNet trunk (full width, random weights), three stride-2 4x4
transposed convolutions with BatchNorm and ReLU, a 1x1 convolution to 17 heatmaps, softmax
soft-argmax; mean Euclidean 2D error against random targets; Adam (lr 1e-3). Prints the median
seconds per step (forward, loss, backward, optimiser) of `--repeats` steps after one warm-up.

  /usr/bin/python3 scripts/peers/train_step_peer.py [--size 128] [--frames 8] [--views 4]
      [--threads 2] [--depth 18] [--decoder-channels 128] [--repeats 7]
"""
import argparse

import torch
import torch.nn as nn
import torchvision

from timing import median_seconds


def baseline_network(depth, decoder_channels, joints=17):
    resnet = getattr(torchvision.models, f"resnet{depth}")()
    trunk = nn.Sequential(resnet.conv1, resnet.bn1, resnet.relu, resnet.maxpool, resnet.layer1,
                          resnet.layer2, resnet.layer3, resnet.layer4)
    features = 512 if depth < 50 else 2048
    layers = []
    for i in range(3):
        layers += [nn.ConvTranspose2d(features if i == 0 else decoder_channels, decoder_channels,
                                      4, stride=2, padding=1, bias=False),
                   nn.BatchNorm2d(decoder_channels), nn.ReLU(inplace=True)]
    layers.append(nn.Conv2d(decoder_channels, joints, 1))
    return nn.Sequential(trunk, nn.Sequential(*layers))


def soft_argmax(heatmaps, size):
    """heatmaps [N, K, h, w] -> [N, K, 2] crop pixels (cell centres of a size x size crop)."""
    n, k, h, w = heatmaps.shape
    p = torch.softmax(heatmaps.reshape(n, k, -1), -1).reshape(n, k, h, w)
    xs = (torch.arange(w) + 0.5) * size / w - 0.5
    ys = (torch.arange(h) + 0.5) * size / h - 0.5
    return torch.stack([(p.sum(2) * xs).sum(-1), (p.sum(3) * ys).sum(-1)], -1)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--frames", type=int, default=8)
    parser.add_argument("--views", type=int, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--depth", type=int, default=18)
    parser.add_argument("--decoder-channels", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    network = baseline_network(args.depth, args.decoder_channels)
    optimiser = torch.optim.Adam(network.parameters(), lr=1e-3)
    images = torch.randn(args.frames * args.views, 3, args.size, args.size)
    targets = torch.rand(args.frames * args.views, 17, 2) * args.size

    def step():
        joints = soft_argmax(network(images), args.size)
        loss = (joints - targets).norm(dim=-1).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    seconds = median_seconds(step, args.repeats)
    print(f"python peer training step: ResNet-{args.depth}, {args.size} px, {args.frames} frames x "
          f"{args.views} views, decoder {args.decoder_channels}, {torch.get_num_threads()} threads, "
          f"torch {torch.__version__}: {seconds * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
