"""Small seed inputs for the bvh and curves fuzz targets, derived at run time from ../shared/data.

usage: make_seeds.py bvh|curves DATA_DIR OUT_DIR

BVH: a sample of files from every dataset (different exporters), each cut to its hierarchy and
the first 3 frames. Curves: every 4th *.keys.json, cut to 4 curves of at most 4 keys. The seeds
are written under build-fuzz/ only; nothing derived from the data is committed.
"""
import json
import pathlib
import sys


def bvh_seeds(data, out):
    for dataset in sorted(p for p in data.iterdir() if p.is_dir()):
        files = sorted(dataset.rglob("*.bvh"))
        for path in files[:: max(1, len(files) // 4)][:4]:
            lines = path.read_bytes().split(b"\n")
            head = next(i for i, l in enumerate(lines) if l.strip().startswith(b"Frame Time"))
            body = [l for l in lines[head + 1:] if l.strip()][:3]
            header = [b"Frames: %d" % len(body) if l.strip().startswith(b"Frames") else l
                      for l in lines[:head + 1]]
            (out / f"{dataset.name}_{path.stem}.bvh").write_bytes(b"\n".join(header + body) + b"\n")


def curve_seeds(data, out):
    for path in sorted(data.rglob("*.keys.json"))[::4]:
        clip = json.loads(path.read_text())
        curves = clip["fcurves"][:4]
        for c in curves:
            c["keyframes"] = c["keyframes"][:4]
        clip["fcurves"] = curves
        clip["key_frames_union"] = sorted({float(round(k["frame"])) for c in curves
                                           for k in c["keyframes"]})
        (out / path.name).write_text(json.dumps(clip, indent=1))


if __name__ == "__main__":
    kind, data, out = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
    out.mkdir(parents=True, exist_ok=True)
    {"bvh": bvh_seeds, "curves": curve_seeds}[kind](data, out)
