#!/usr/bin/python3
"""mvpose's network in plain PyTorch: rebuild an `mvpose export` file without mvpose.

An export (`mvpose export --checkpoint run/checkpoints/best.ckpt --out model.pt`) is a dict of
tensors that torch.load reads: every parameter and buffer of the network under its mvpose name,
plus "mvpose.meta" (YAML text: joints, input size, normalisation, the run's resolved config) and
"mvpose.checksum" (CRC-32 of the other entries). This module rebuilds the same network from it
with torch and torchvision-free code that mirrors lib/models and lib/geometry one to one:

    import sys; sys.path.insert(0, "scripts")
    import mvpose_model
    model, meta = mvpose_model.load("model.pt")     # eval mode, float32, CPU
    out = model(images, proj, valid)
    # images [B, V, 3, H, W]: crops of H = W = meta["input_size"] pixels, RGB in [0, 1],
    #   normalised with meta["mean"] and meta["std"];
    # proj [B, V, 3, 4]: P = K [R | t] mapping world millimetres to pixels of those crops;
    # valid [B, V] bool: False drops a view.
    # out["joints_3d"] [B, K, 3] millimetres (NaN where fewer than two views are usable),
    # out["joints_2d"] [B, V, K, 2] crop pixels, out["heatmaps"], out["confidence"], and for
    # canonical fusion out["p3d"], the camera-independent code.

Run as a script it checks itself against mvpose: every SAMPLE is a torch.load-readable dict of
inputs (images, proj, valid) and of the outputs mvpose computed for them (heatmaps, joints_2d,
confidence, joints_3d); it prints, as JSON, the largest absolute difference of each output:

    /usr/bin/python3 scripts/mvpose_model.py model.pt SAMPLE.pt [SAMPLE.pt ...] [--double]
        [--report FILE]
"""
import argparse
import json
import math
import sys
import zlib

import torch
import torch.nn as nn
import torch.nn.functional as F
import yaml

FORMAT_VERSION = 1
ENCODER_STRIDE = 32


# --- Encoder: torchvision's ResNet layout and names, any stem width (lib/models/resnet.h). ---

def _conv(inputs, outputs, kernel, stride=1):
    return nn.Conv2d(inputs, outputs, kernel, stride, (kernel - 1) // 2, bias=False)


def _downsample(inputs, outputs, stride):
    if stride == 1 and inputs == outputs:
        return None
    return nn.Sequential(_conv(inputs, outputs, 1, stride), nn.BatchNorm2d(outputs))


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inputs, planes, stride):
        super().__init__()
        self.conv1, self.bn1 = _conv(inputs, planes, 3, stride), nn.BatchNorm2d(planes)
        self.conv2, self.bn2 = _conv(planes, planes, 3), nn.BatchNorm2d(planes)
        self.downsample = _downsample(inputs, planes, stride)

    def forward(self, x):
        y = self.bn2(self.conv2(F.relu(self.bn1(self.conv1(x)))))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, inputs, planes, stride):
        super().__init__()
        self.conv1, self.bn1 = _conv(inputs, planes, 1), nn.BatchNorm2d(planes)
        self.conv2, self.bn2 = _conv(planes, planes, 3, stride), nn.BatchNorm2d(planes)
        self.conv3, self.bn3 = _conv(planes, planes * 4, 1), nn.BatchNorm2d(planes * 4)
        self.downsample = _downsample(inputs, planes * 4, stride)

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn3(self.conv3(F.relu(self.bn2(self.conv2(y)))))
        return F.relu(y + (x if self.downsample is None else self.downsample(x)))


_DEPTHS = {18: (BasicBlock, [2, 2, 2, 2]), 34: (BasicBlock, [3, 4, 6, 3]),
           50: (Bottleneck, [3, 4, 6, 3]), 101: (Bottleneck, [3, 4, 23, 3]),
           152: (Bottleneck, [3, 8, 36, 3])}


class ResNet(nn.Module):
    """The encoder: conv1 .. layer4, output stride 32, no classifier."""

    def __init__(self, depth, width):
        super().__init__()
        block, counts = _DEPTHS[depth]
        self.conv1, self.bn1 = _conv(3, width, 7, 2), nn.BatchNorm2d(width)
        inputs = width
        for stage, count in enumerate(counts):
            blocks = []
            for index in range(count):
                stride = 2 if stage > 0 and index == 0 else 1
                blocks.append(block(inputs, width << stage, stride))
                inputs = (width << stage) * block.expansion
            setattr(self, f"layer{stage + 1}", nn.Sequential(*blocks))
        self.out_channels = inputs

    def forward(self, images):
        x = F.max_pool2d(F.relu(self.bn1(self.conv1(images))), 3, 2, 1)
        return self.layer4(self.layer3(self.layer2(self.layer1(x))))


# --- Feature transform layers (lib/models/ftl.cpp). ---

def decompose_projection(proj):
    """P [N, 3, 4] = λ K [R | t] -> K, R, t by RQ, with the sign making det(K R) positive."""
    sign = torch.where(torch.linalg.det(proj[:, :, :3]) < 0, -1.0, 1.0).to(proj.dtype)
    p = proj * sign.view(-1, 1, 1)
    m = p[:, :, :3]
    q, u = torch.linalg.qr(m.flip(1).transpose(1, 2))
    k = u.transpose(1, 2).flip(1, 2)
    r = q.transpose(1, 2).flip(1)
    d = torch.sign(torch.diagonal(k, 0, 1, 2))
    k = k * d.unsqueeze(1)
    r = r * d.unsqueeze(2)
    t = torch.linalg.solve(k, p[:, :, 3:4]).squeeze(2)
    return k / k[:, 2, 2].view(-1, 1, 1), r, t


def ftl_matrices(proj, ftl):
    """(world_from_view, view_from_world) per camera: (Rᵀ, R) or (P⁺, P) of a scaled P."""
    if ftl["transform"] == "rotation":
        r = decompose_projection(proj)[1]
        return r.transpose(1, 2), r
    if ftl["normalisation"] == "intrinsics":
        _, r, t = decompose_projection(proj)
        a = torch.cat([r, (t * 1e-3).unsqueeze(2)], 2)
    else:
        a = torch.cat([proj[:, :, :3], proj[:, :, 3:4] * 1e-3], 2)
        a = a / a.pow(2).sum((1, 2), keepdim=True).sqrt()
    return torch.linalg.solve(a @ a.transpose(1, 2), a).transpose(1, 2), a


def ftl_apply(features, matrices, layout):
    n, c, h, w = features.shape
    d_out, d_in = matrices.shape[1:]
    m = matrices.to(features.dtype)
    if layout == "per_position":
        points = features.reshape(n, c // d_in, d_in, h, w)
        return torch.einsum("nij,npjhw->npihw", m, points).reshape(n, c // d_in * d_out, h, w)
    points = features.reshape(n, c * h * w // d_in, d_in)
    return (points @ m.transpose(1, 2)).reshape(n, c * d_out // d_in, h, w)


# --- Fusion modules (lib/models/fusion.cpp). ---

def _harmless_proj(proj, valid):
    identity = torch.eye(3, 4, dtype=proj.dtype).expand_as(proj)
    return torch.where(valid[..., None, None], proj, identity)


def _mask_views(x, valid):
    return torch.where(valid[:, :, None, None, None], x, torch.zeros_like(x))


class Fusion(nn.Module):
    def __init__(self, model, feature_channels):
        super().__init__()
        self.kind, self.ftl = model["fusion"], model["ftl"]
        if self.kind == "baseline":
            return
        c, v = model["channels"], model["views"]
        world_dim = 4 if self.ftl["transform"] == "pseudo_inverse" else 3
        self.channels = c
        self.code_channels = c // 3 * world_dim
        self.down = nn.Conv2d(feature_channels, c, 1)
        if self.kind == "fusion":
            self.fuse1, self.fuse2 = nn.Conv2d(v * c, v * c, 1), nn.Conv2d(v * c, v * c, 1)
        else:
            cw = self.code_channels
            inputs = v * cw if self.ftl["combine"] == "concat" else cw
            self.fuse1, self.fuse2 = nn.Conv2d(inputs, cw, 1), nn.Conv2d(cw, cw, 1)
        self.up = nn.Conv2d(c, feature_channels, 1)

    def lift(self, p3d, proj):
        """The shared code seen by each camera (Eq. 3), lifted to the decoder's channels."""
        b, v = proj.shape[:2]
        _, cw, h, w = p3d.shape
        code = p3d.unsqueeze(1).expand(b, v, cw, h, w).reshape(b * v, cw, h, w)
        view = ftl_apply(code, ftl_matrices(proj.reshape(b * v, 3, 4), self.ftl)[1],
                         self.ftl["layout"])
        return self.up(view).view(b, v, -1, h, w)

    def forward(self, features, proj, valid):
        if self.kind == "baseline":
            return features, None
        b, v, _, h, w = features.shape
        c = self.channels
        z = self.down(features.reshape(b * v, -1, h, w))
        if self.kind == "fusion":
            z = _mask_views(z.view(b, v, c, h, w), valid).reshape(b, v * c, h, w)
            z = self.fuse2(F.relu(self.fuse1(z)))
            return self.up(z.reshape(b * v, c, h, w)).view(b, v, -1, h, w), None
        cameras = _harmless_proj(proj, valid)
        world = ftl_apply(z, ftl_matrices(cameras.reshape(b * v, 3, 4), self.ftl)[0],
                          self.ftl["layout"])  # Eq. 1
        cw = world.shape[1]
        world = _mask_views(world.view(b, v, cw, h, w), valid)
        if self.ftl["combine"] == "concat":
            fused = world.reshape(b, v * cw, h, w)
        else:
            count = valid.sum(1).clamp_min(1).to(world.dtype).view(b, 1, 1, 1)
            fused = world.sum(1) / count
        p3d = self.fuse2(F.relu(self.fuse1(fused)))  # Eq. 2
        return self.lift(p3d, cameras), p3d


# --- Decoder and soft-argmax (lib/models/decoder.cpp, soft_argmax.cpp). ---

class Decoder(nn.Module):
    def __init__(self, inputs, channels, kernel, joints):
        super().__init__()
        for index in (1, 2, 3):
            setattr(self, f"deconv{index}", nn.ConvTranspose2d(
                inputs if index == 1 else channels, channels, kernel, stride=2, padding=1,
                output_padding=1 if kernel == 3 else 0, bias=False))
            setattr(self, f"bn{index}", nn.BatchNorm2d(channels))
        self.final_layer = nn.Conv2d(channels, joints, 1)

    def forward(self, x):
        for index in (1, 2, 3):
            x = F.relu(getattr(self, f"bn{index}")(getattr(self, f"deconv{index}")(x)))
        return self.final_layer(x)


def soft_argmax(heatmaps, height, width, normalisation, beta):
    """heatmaps [N, K, h, w] -> joints [N, K, 2] (cell centres at (j + 0.5) s - 0.5), confidence."""
    n, k, h, w = heatmaps.shape
    flat = heatmaps.reshape(n, k, h * w)
    if normalisation == "softmax":
        p = torch.softmax(flat * beta, -1)
    else:
        rectified = F.relu(flat) + 1e-12
        p = rectified / rectified.sum(-1, keepdim=True)
    xs = (torch.arange(w, dtype=heatmaps.dtype) + 0.5) * (width / w) - 0.5
    ys = (torch.arange(h, dtype=heatmaps.dtype) + 0.5) * (height / h) - 0.5
    grid = p.view(n, k, h, w)
    joints = torch.stack([(grid.sum(2) * xs).sum(-1), (grid.sum(3) * ys).sum(-1)], -1)
    return joints, p.max(-1)[0]


# --- Triangulation (lib/geometry/triangulation.cpp): conditioned DLT, SII or SVD. ---

def _sqrt_eps(dtype):
    return math.sqrt(torch.finfo(dtype).eps)


def _conditioned_system(points, proj, weight):
    """points [N, V, 2], proj [N, V, 3, 4], weight [N, V] -> A [N, 2V, 4] in a world frame
    centred on the used cameras and scaled by their spread, with unit rows times normalised
    confidences; and (shift [N, 3], scale [N], valid [N])."""
    dtype = points.dtype
    tiny = torch.finfo(torch.float32).tiny
    used = weight > 0
    identity = torch.eye(3, 4, dtype=dtype).expand_as(proj)
    proj = torch.where(used[..., None, None], proj, identity)
    points = torch.where(used[..., None], points, torch.zeros_like(points))
    weight = torch.where(used, weight, torch.zeros_like(weight))
    used_count = used.sum(1)
    enough = used_count >= 2
    rows = proj[:, :, :2, :] - points.unsqueeze(-1) * proj[:, :, 2:3, :]  # [N, V, 2, 4]
    m = proj[:, :, :, :3]
    det = torch.linalg.det(m)
    row_products = (m * m).sum(-1).prod(-1)
    degenerate = ~((det * det) > _sqrt_eps(dtype) ** 2 * row_products) & used
    safe_m = torch.where(degenerate[..., None, None], torch.eye(3, dtype=dtype).expand_as(m), m)
    centres = -torch.linalg.solve(safe_m, proj[:, :, :, 3:4]).squeeze(-1)  # [N, V, 3]
    in_rig = (used & ~degenerate).to(dtype)
    count = in_rig.sum(1).clamp_min(1)
    centroid = (centres * in_rig.unsqueeze(-1)).sum(1) / count.unsqueeze(-1)
    distance = (centres - centroid.unsqueeze(1)).pow(2).sum(-1).clamp_min(tiny).sqrt()
    spread = (distance * in_rig).sum(1) / count
    coincident = ~(spread > _sqrt_eps(dtype) * centroid.norm(dim=-1))
    scale = torch.where(coincident, torch.ones_like(spread), spread)
    valid = enough & ~(degenerate.any(1) | coincident)
    conditioned = torch.cat([rows[..., :3] * scale[:, None, None, None],
                             rows[..., 3:] + (rows[..., :3] * centroid[:, None, None, :])
                             .sum(-1, keepdim=True)], -1)
    largest = weight.max(1)[0]
    relative = weight / torch.where(largest > 0, largest, torch.ones_like(largest)).unsqueeze(1)
    mean_square = (relative * relative).sum(1) / used_count.clamp_min(1)
    normalised = relative * mean_square.clamp_min(tiny).rsqrt().unsqueeze(1)
    factor = conditioned.pow(2).sum(-1).clamp_min(tiny).rsqrt() * normalised.unsqueeze(-1)
    a = (conditioned * factor.unsqueeze(-1)).reshape(points.shape[0], -1, 4)
    return a, centroid, scale, valid


def triangulate(points, proj, weight, method, dlt):
    """points [..., V, 2], proj [..., V, 3, 4], weight [..., V] -> [..., 3], NaN where a point
    cannot be triangulated (fewer than two usable views, degenerate cameras, at infinity)."""
    shape = points.shape[:-2]
    views = points.shape[-2]
    a, shift, scale, valid = _conditioned_system(
        points.reshape(-1, views, 2), proj.to(points.dtype).reshape(-1, views, 3, 4),
        weight.to(points.dtype).reshape(-1, views))
    n = a.shape[0]
    eye = torch.eye(4, dtype=a.dtype).expand(n, 4, 4)
    if method == "svd":
        if a.shape[1] < 4:
            a = torch.cat([a, a.new_zeros(n, 4 - a.shape[1], 4)], 1)
        stand_in = a.new_zeros(a.shape[1], 4)
        stand_in[:4] = torch.diag(torch.arange(4, 0, -1, dtype=a.dtype))
        a = torch.where(valid.view(n, 1, 1), a, stand_in)
        x = torch.linalg.svd(a, full_matrices=False)[2][:, 3, :]
    else:
        # Algorithm 1 from the deterministic start (0, 0, 0, 1): x <- (AᵀA + σI)⁻¹ x, normalised.
        h = torch.where(valid.view(n, 1, 1), a.transpose(1, 2) @ a, eye) + dlt["sigma"] * eye
        x = a.new_zeros(n, 4, 1)
        x[:, 3] = 1
        for _ in range(dlt["iterations"]):
            x = torch.linalg.solve(h, x)
            x = x / x.norm(dim=1, keepdim=True)
        x = x.squeeze(-1)
    ok = valid & (x[:, 3].abs() > _sqrt_eps(x.dtype))
    world = shift + x[:, :3] * (scale / torch.where(ok, x[:, 3], torch.ones_like(scale)))[:, None]
    world = torch.where(ok[:, None], world, torch.full_like(world, float("nan")))
    return world.reshape(*shape, 3)


# --- The whole network (lib/models/multiview_pose.cpp). ---

class MultiViewPose(nn.Module):
    def __init__(self, model):
        super().__init__()
        self.settings = model
        backbone = model["backbone"]
        self.encoder = ResNet(backbone["depth"], backbone["width"])
        self.fusion = Fusion(model, self.encoder.out_channels)
        decoder = model["decoder"]
        self.decoder = Decoder(self.encoder.out_channels, decoder["channels"], decoder["kernel"],
                               model["joints"])

    def forward(self, images, proj, valid):
        b, v, _, h, w = images.shape
        valid = valid.to(torch.bool)
        features = self.encoder(images.reshape(b * v, 3, h, w))
        features, p3d = self.fusion(features.view(b, v, *features.shape[1:]), proj, valid)
        f, fh, fw = features.shape[2:]
        heatmaps = self.decoder(features.reshape(b * v, f, fh, fw))
        settings = self.settings["soft_argmax"]
        joints, confidence = soft_argmax(heatmaps, fh * ENCODER_STRIDE, fw * ENCODER_STRIDE,
                                         settings["normalisation"], settings["beta"])
        joints_2d, confidence = joints.view(b, v, -1, 2), confidence.view(b, v, -1)
        k = joints_2d.shape[2]
        weight = valid.to(joints_2d.dtype).unsqueeze(1).expand(b, k, v)
        if self.settings["heatmap_confidence"]:
            weight = weight * confidence.permute(0, 2, 1)
        cameras = proj.to(joints_2d.dtype).unsqueeze(1).expand(b, k, v, 3, 4)
        joints_3d = triangulate(joints_2d.permute(0, 2, 1, 3), cameras, weight,
                                self.settings["triangulation"], self.settings["dlt"])
        out = {"heatmaps": heatmaps.view(b, v, *heatmaps.shape[1:]), "joints_2d": joints_2d,
               "confidence": confidence, "joints_3d": joints_3d}
        if p3d is not None:
            out["p3d"] = p3d
        return out


def checksum(entries):
    """The export's CRC-32: for each key in byte order, its bytes, a NUL, the tensor's bytes."""
    crc = 0
    for key in sorted(entries):
        crc = zlib.crc32(key.encode() + b"\0" + entries[key].contiguous().numpy().tobytes(), crc)
    return crc


def load(path):
    """(model in eval mode, metadata dict) from an `mvpose export` file; raises ValueError naming
    the file when it is not one, is corrupt, or its weights do not fit its config."""
    try:
        entries = torch.load(path, map_location="cpu")
    except Exception as error:  # torch.load raises several kinds for a file it cannot read
        raise ValueError(f"{path}: torch.load cannot read it ({error}); a training checkpoint "
                         "(MVPOSECK) must be exported first: mvpose export --checkpoint "
                         f"{path} --out model.pt") from error
    if not isinstance(entries, dict) or "mvpose.meta" not in entries:
        raise ValueError(f"{path}: not an mvpose export (no 'mvpose.meta' entry); write one "
                         "with mvpose export --checkpoint RUN/checkpoints/best.ckpt --out FILE")
    stored = entries.pop("mvpose.checksum", None)
    if stored is not None and checksum(entries) != int(stored):
        raise ValueError(f"{path}: corrupt export: its weights do not match its checksum")
    meta = yaml.safe_load(bytes(entries.pop("mvpose.meta").numpy()).decode())
    if meta.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: export format {meta.get('format_version')}, this module "
                         f"reads {FORMAT_VERSION}")
    meta["config"] = yaml.safe_load(meta["config"])
    model = MultiViewPose(meta["config"]["model"])
    result = model.load_state_dict(entries, strict=False)
    if result.missing_keys or result.unexpected_keys:
        raise ValueError(f"{path}: the weights do not fit the model: missing "
                         f"{result.missing_keys[:8]}, unexpected {result.unexpected_keys[:8]}")
    return model.eval(), meta


def compare(model, sample):
    """Largest absolute difference of each output between this module and mvpose's, on the
    inputs of `sample` (NaN in both counts as equal, NaN in one as infinite)."""
    with torch.no_grad():
        out = model(sample["images"], sample["proj"], sample["valid"])
    differences = {}
    for name in ("heatmaps", "joints_2d", "confidence", "joints_3d", "p3d"):
        if name not in sample:
            continue
        ours, theirs = out[name], sample[name].to(out[name].dtype)
        if ours.shape != theirs.shape:
            differences[name] = math.inf
            continue
        both_nan = torch.isnan(ours) & torch.isnan(theirs)
        gap = torch.where(both_nan, torch.zeros_like(ours), (ours - theirs).abs())
        differences[name] = float(torch.nan_to_num(gap, nan=math.inf).max())
    return differences


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", help="an mvpose export (mvpose export --out FILE)")
    parser.add_argument("samples", nargs="+", help="dicts of inputs and mvpose's outputs")
    parser.add_argument("--double", action="store_true", help="run in float64")
    parser.add_argument("--report", help="write the JSON report here instead of stdout")
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        model, _ = load(args.model)
    except ValueError as error:
        sys.exit(f"error: {error}")
    if args.double:
        model = model.double()
    report = {}
    for path in args.samples:
        sample = torch.load(path, map_location="cpu")
        if args.double:
            sample = {k: v.double() if v.is_floating_point() else v for k, v in sample.items()}
        report[path] = compare(model, sample)
    text = json.dumps(report, indent=1)
    if args.report:
        with open(args.report, "w") as out:
            out.write(text + "\n")
    else:
        print(text)


if __name__ == "__main__":
    main()
