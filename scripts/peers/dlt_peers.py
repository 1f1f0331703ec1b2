#!/usr/bin/python3
"""Python peers of `mvpose bench dlt`: DLT on Debian's python3-torch (the LibTorch mvpose links).

Two peers, each timed forward and forward+backward (gradient to the 2D points) at 4 views:
  svd   the batched-SVD DLT most reproductions use: the last right singular vector of the
        unconditioned 2V x 4 design matrix (torch.linalg.svd);
  sii   DLT-SII as the paper's official PyTorch code writes it: B = AᵀA + σI solved with
        torch.linalg.solve at every iteration (T = 2, σ = 1e-3) from a random unit start.
Prints one CSV row per batch size: median seconds of `--repeats` runs after one warm-up.

  /usr/bin/python3 scripts/peers/dlt_peers.py [--threads 2] [--repeats 5] [--max-batch 100000]
"""
import argparse

import torch

from timing import median_seconds


def design_matrix(projections, points):
    """projections [N, V, 3, 4], points [N, V, 2] -> A [N, 2V, 4] (rows u p³ - p¹, v p³ - p²)."""
    u_rows = points[..., 0:1] * projections[..., 2, :] - projections[..., 0, :]
    v_rows = points[..., 1:2] * projections[..., 2, :] - projections[..., 1, :]
    return torch.stack([u_rows, v_rows], 2).reshape(points.shape[0], -1, 4)


def svd_dlt(projections, points):
    _, _, vh = torch.linalg.svd(design_matrix(projections, points), full_matrices=False)
    x = vh[:, -1]
    return x[:, :3] / x[:, 3:]


def sii_dlt(projections, points, iterations=2, sigma=1e-3):
    a = design_matrix(projections, points)
    shifted = a.transpose(1, 2) @ a + sigma * torch.eye(4, dtype=a.dtype)
    x = torch.rand(a.shape[0], 4, 1, dtype=a.dtype)
    x = x / x.norm(dim=1, keepdim=True)
    for _ in range(iterations):
        x = torch.linalg.solve(shifted, x)
        x = x / x.norm(dim=1, keepdim=True)
    x = x[..., 0]
    return x[:, :3] / x[:, 3:]


def ring_rig(views=4):
    """A ring of cameras 5 m from the origin looking at it (f = 1145 px, 1000 px images)."""
    rig = []
    for i in range(views):
        angle = torch.tensor(2 * torch.pi * i / views + 0.3)
        centre = torch.stack([5000 * torch.cos(angle), 5000 * torch.sin(angle), torch.tensor(1500.0)])
        forward = -centre / centre.norm()
        right = torch.linalg.cross(forward, torch.tensor([0.0, 0.0, 1.0]))
        right = right / right.norm()
        down = torch.linalg.cross(forward, right)
        rotation = torch.stack([right, down, forward])
        k = torch.tensor([[1145.0, 0, 500], [0, 1145.0, 500], [0, 0, 1]])
        rig.append(k @ torch.cat([rotation, (-rotation @ centre)[:, None]], 1))
    return torch.stack(rig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--max-batch", type=int, default=100000)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    rig = ring_rig()
    print(f"# torch {torch.__version__}, {torch.get_num_threads()} threads, 4 views, float32")
    print("batch,svd_forward_s,sii_forward_s,svd_forward_backward_s,sii_forward_backward_s")
    batch = 100
    while batch <= args.max_batch:
        world = torch.rand(batch, 3) * 2000 - 1000
        world[:, 2] += 1000
        homogeneous = torch.cat([world, torch.ones(batch, 1)], 1)
        image = torch.einsum("vij,nj->nvi", rig, homogeneous)
        points = image[..., :2] / image[..., 2:] + 5 * torch.randn(batch, 4, 2)
        projections = rig.expand(batch, 4, 3, 4).contiguous()
        with_grad = points.clone().requires_grad_()

        def backward(solver):
            torch.autograd.grad(solver(projections, with_grad).sum(), [with_grad])

        row = [median_seconds(lambda: svd_dlt(projections, points), args.repeats),
               median_seconds(lambda: sii_dlt(projections, points), args.repeats),
               median_seconds(lambda: backward(svd_dlt), args.repeats),
               median_seconds(lambda: backward(sii_dlt), args.repeats)]
        print(f"{batch}," + ",".join(f"{t:.6g}" for t in row), flush=True)
        batch *= 10


if __name__ == "__main__":
    main()
