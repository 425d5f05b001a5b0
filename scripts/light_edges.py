"""Splits each image's masked relMSE into the part from the pixels on a sharp edge of
the light (a shadow's or a sun patch's boundary) and the rest.

Usage (from the repository root):
  python3 scripts/light_edges.py SCENE.toml REFERENCE.exr IMAGE.exr ...

The mask is `icpreview compare --away-from-edges SCENE` (geometric edges out, saved
with --save-mask). A masked pixel is on a light edge where the reference's grey value
(the mean of R, G, B) and one of its four neighbours' differ by more than a factor
LIGHT_EDGE_RATIO: there a renderer that traces the pixel's centre and the
box-filtered reference disagree by design, as on a geometric edge. relMSE is
icpreview's, mean((t − r)² / (r² + 0.01)) over the masked pixels and the channels;
the light-edge part is that sum over the light-edge pixels divided by all masked
pixels, so the two parts add up to the whole; `rest` is the relMSE over the masked
pixels off the light edges alone.

Reads uncompressed, RLE or ZIP OpenEXR files of float32 R, G, B (scanlines or
tiles, one level), as icpreview and radiance_peer.py write them. Needs numpy.
"""

import os
import struct
import subprocess
import sys
import tempfile
import zlib

import numpy as np

ICPREVIEW = os.path.join("target", "release", "icpreview")
LIGHT_EDGE_RATIO = 1.5


def _unpack(raw, comp):
    """The bytes of one chunk as written before compression."""
    if comp == 1:  # RLE
        out, i = bytearray(), 0
        while i < len(raw):
            c = struct.unpack_from("b", raw, i)[0]
            i += 1
            if c < 0:
                out += raw[i : i - c]
                i -= c
            else:
                out += bytes([raw[i]]) * (c + 1)
                i += 1
    elif comp in (2, 3):  # ZIPS, ZIP
        out = zlib.decompress(raw)
    else:
        raise ValueError(f"compression {comp} is not read")
    t = np.frombuffer(bytes(out), np.uint8).astype(np.int64)
    t = (np.cumsum(np.concatenate([t[:1], t[1:] - 128])) & 255).astype(np.uint8)  # the predictor
    half = (len(t) + 1) // 2
    b = np.empty(len(t), np.uint8)
    b[0::2], b[1::2] = t[:half], t[half:]  # the two byte halves interleaved again
    return b.tobytes()


def read_exr(path):
    """(height, width, 3) float32 RGB of an OpenEXR file."""
    with open(path, "rb") as f:
        d = f.read()
    pos, attrs = 8, {}
    while d[pos] != 0:
        e = d.index(b"\0", pos)
        name = d[pos:e].decode()
        pos = d.index(b"\0", e + 1) + 1
        (n,) = struct.unpack_from("<i", d, pos)
        attrs[name] = d[pos + 4 : pos + 4 + n]
        pos += 4 + n
    pos += 1
    x0, y0, x1, y1 = struct.unpack("<iiii", attrs["dataWindow"])
    w, h = x1 - x0 + 1, y1 - y0 + 1
    comp = attrs["compression"][0]
    ch, names, p = attrs["channels"], [], 0
    while ch[p] != 0:
        e = ch.index(b"\0", p)
        names.append(ch[p:e].decode())
        if struct.unpack_from("<i", ch, e + 1)[0] != 2:
            raise ValueError(f"{path}: channel {names[-1]} is not float32")
        p = e + 17
    tiled = "tiles" in attrs
    if tiled:
        tw, th = struct.unpack_from("<II", attrs["tiles"])
        chunks = (-(-w // tw)) * (-(-h // th))
    else:
        lines = {0: 1, 1: 1, 2: 1, 3: 16}[comp]
        chunks = -(-h // lines)
    offsets = struct.unpack_from(f"<{chunks}Q", d, pos)
    img = np.zeros((h, w, len(names)), np.float32)
    for o in offsets:
        if tiled:
            tx, ty, _, _, size = struct.unpack_from("<iiiii", d, o)
            raw, cx, cy = d[o + 20 : o + 20 + size], tx * tw, ty * th
            cw, ch_ = min(tw, w - cx), min(th, h - cy)
        else:
            y, size = struct.unpack_from("<ii", d, o)
            raw, cx, cy = d[o + 8 : o + 8 + size], 0, y - y0
            cw, ch_ = w, min(lines, h - cy)
        if size < ch_ * cw * 4 * len(names):
            raw = _unpack(raw, comp)
        a = np.frombuffer(raw, np.float32).reshape(ch_, len(names), cw)
        img[cy : cy + ch_, cx : cx + cw] = a.transpose(0, 2, 1)
    return img[:, :, [names.index(c) for c in "RGB"]]


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    scene, reference, images = sys.argv[1], sys.argv[2], sys.argv[3:]
    ref = read_exr(reference)
    with tempfile.TemporaryDirectory() as tmp:
        mask_path = os.path.join(tmp, "mask.exr")
        cmd = [ICPREVIEW, "compare", reference, reference, "--away-from-edges", scene, "--save-mask", mask_path]
        subprocess.run(cmd, check=True, capture_output=True)
        mask = read_exr(mask_path)[:, :, 0] > 0.5
    grey = ref.mean(axis=2)
    pad = np.pad(grey, 1, mode="edge")
    q = np.ones_like(grey)
    for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
        n = pad[dy : dy + grey.shape[0], dx : dx + grey.shape[1]]
        q = np.maximum(q, np.maximum(n / grey, grey / n))
    edge = (q > LIGHT_EDGE_RATIO) & mask
    n_mask = mask.sum()
    print(f"masked pixels {n_mask}, on a light edge {edge.sum()} ({edge.sum() / n_mask:.1%})")
    print("image,relmse,light_edge_part,share,rest")
    for path in images:
        e = ((read_exr(path) - ref) ** 2 / (ref**2 + 0.01)).mean(axis=2)
        total, part = e[mask].sum() / n_mask, e[edge].sum() / n_mask
        rest = e[mask & ~edge].mean()
        print(f"{path},{total:.4e},{part:.4e},{part / total:.3f},{rest:.4e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
