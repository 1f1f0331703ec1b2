#!/usr/bin/env python3
"""Where data-parallel training stops scaling: a model on paper for the `full` variant.

Per step, every process sends and receives its gradients through a ring all-reduce,
2 (N - 1) / N x G bytes over the slowest link (G: the gradient bytes, float32), plus
2 (N - 1) hops of latency. Against it stands a process's compute per step: forward + backward, about 3 forward
passes, of its frames, from a measured forward time per frame (the paper's Table 4: 0.04 s per
4-view frame for ResNet-152 canonical fusion at 256 px on a Pascal TITAN X) or from the
network's FLOPs at a stated sustained throughput. With mvpose's buckets the all-reduce overlaps the backward pass
(two thirds of the compute), so a step takes max(compute, forward + all-reduce) at best and
compute + all-reduce at worst.

The parameter and FLOP counts come from `mvpose bench model` (its `parameters` and
`GFLOP/frame` columns), e.g. for the paper's canonical fusion (70,317,221 and 136.15):
  build/mvpose bench model --config configs/train/h36m_paper.yaml --variants canonical \
      --repeats 1 --batch 1 --device cpu
Usage:
  /usr/bin/python3 experiments/data_parallel/scaling_model.py --params 70317221 \
      --gflop-per-frame 136.15 [--forward-seconds-per-frame 0.04 | --tflops T] \
      [--frames-per-process 8]
"""
import argparse


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--params', type=float, required=True, help='trainable parameters')
    parser.add_argument('--gflop-per-frame', type=float, required=True,
                        help='forward GFLOP per multi-view frame (all views)')
    parser.add_argument('--forward-seconds-per-frame', type=float,
                        help='measured forward time of one frame on one GPU')
    parser.add_argument('--frames-per-process', type=int, default=8,
                        help='frames of the global batch each process takes')
    parser.add_argument('--tflops', type=float, default=None,
                        help='sustained training throughput of one GPU, TFLOP/s')
    args = parser.parse_args()

    gradient_bytes = 4 * args.params
    if (args.tflops is None) == (args.forward_seconds_per_frame is None):
        parser.error('give one of --forward-seconds-per-frame and --tflops')
    if args.tflops is not None:
        forward_per_frame = args.gflop_per_frame * 1e9 / (args.tflops * 1e12)
        source = f'{args.gflop_per_frame:.0f} GFLOP at {args.tflops:g} TFLOP/s'
    else:
        forward_per_frame = args.forward_seconds_per_frame
        source = f'{1e3 * forward_per_frame:.0f} ms measured'
    compute = 3 * forward_per_frame * args.frames_per_process
    forward = compute / 3
    links = [('NVLink-class, 25 GB/s', 25e9, 5e-6), ('10 GbE, 1.25 GB/s', 1.25e9, 50e-6)]
    print(f'Gradients: {args.params / 1e6:.1f} M parameters, {gradient_bytes / 1e6:.0f} MB per step. '
          f'Compute per process and step: 3 x {args.frames_per_process} frames x forward '
          f'({source} per frame) = {1e3 * compute:.0f} ms.\n')
    print('| link | processes | all-reduce per step | step, overlapped | step, not overlapped '
          '| scaling efficiency, overlapped / not |')
    print('|---|---|---|---|---|---|')
    for name, bandwidth, latency in links:
        for n in (8, 64):
            allreduce = 2 * (n - 1) / n * gradient_bytes / bandwidth + 2 * (n - 1) * latency
            overlapped = max(compute, forward + allreduce)
            print(f'| {name} | {n} | {1e3 * allreduce:.0f} ms | {1e3 * overlapped:.0f} ms | '
                  f'{1e3 * (compute + allreduce):.0f} ms | {100 * compute / overlapped:.0f}% / '
                  f'{100 * compute / (compute + allreduce):.0f}% |')


if __name__ == '__main__':
    main()
