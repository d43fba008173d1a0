"""`magicmirror train`: generate (or load) the translation training data, train the VAE-CycleGAN,
export ONNX weights. Builtin-pack weights go to magicmirror/data/translation/builtin (shipped);
any other pack's to <cache>/translation/<name> (never shipped: ICT-derived weights stay local)."""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from magicmirror.errors import InputError
from magicmirror.facemodel.pack import FaceModel, load_pack
from magicmirror.settings import get_settings


def resolve_face_model(name: str) -> FaceModel:
    """'builtin' | 'ict' | 'synthetic' (tests) | a path to a pack .npz."""
    if name == "synthetic":
        from magicmirror.translation.synthetic import synthetic_face_model
        return synthetic_face_model()
    if name.endswith(".npz"):
        return load_pack(Path(name))
    from magicmirror.facemodel import load_face_model

    return load_face_model(name, get_settings().ict_files())


def load_caricature_folder(folder: Path, n_vertices: int) -> np.ndarray:
    """Registered caricature meshes (.obj/.ply/.npy, the pack's topology) -> (m, n, 3) float32 cm."""
    import trimesh

    shapes = []
    for path in sorted(folder.iterdir()):
        if path.suffix == ".npy":
            v = np.load(path, allow_pickle=False)
        elif path.suffix in (".obj", ".ply"):
            v = np.asarray(trimesh.load(path, process=False, force="mesh").vertices)
        else:
            continue
        if v.shape != (n_vertices, 3):
            raise InputError(f"{path}: {v.shape} vertices, the face model has ({n_vertices}, 3)")
        shapes.append(v.astype(np.float32))
    if not shapes:
        raise InputError(f"{folder}: no .obj, .ply or .npy caricature meshes")
    return np.stack(shapes)


def cached_data(model: FaceModel, config, cache_dir: Path):
    """Generate the training data once per (pack, config) and keep it in the cache."""
    from magicmirror.translation.data import DomainSet, TranslationData, generate
    from magicmirror.translation.export import triangles_checksum

    key = hashlib.sha256(
        json.dumps(
            [model.name, triangles_checksum(model.triangles), float(np.abs(model.identity_modes).sum()), asdict(config)]
        ).encode()
    ).hexdigest()[:12]
    path = cache_dir / "translation" / f"data-{model.name}-{key}.npz"
    sets = [f.name for f in fields(TranslationData)]
    if path.is_file():
        with np.load(path) as d:
            return TranslationData(*(DomainSet(d[f"{s}_v"], d[f"{s}_i"], d[f"{s}_e"]) for s in sets))
    data = generate(model, config)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part.npz")
    np.savez(tmp, **{f"{s}_{k}": getattr(getattr(data, s), a) for s in sets
                     for k, a in (("v", "vertices"), ("i", "identity"), ("e", "expression"))})
    tmp.replace(path)
    return data


def save_checkpoint(trained, path: Path) -> None:
    """The PyTorch modules (for the benchmark's ONNX-vs-PyTorch check and ablations); kept in the
    cache, never shipped."""
    import torch

    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({k: getattr(trained, k) for k in ("vae_x", "vae_y", "id_y", "g", "f", "config", "log")},
               path.with_name(path.name + ".part"))
    path.with_name(path.name + ".part").replace(path)


def export_checkpoint(checkpoint: Path, model: FaceModel, out: Path | None, cache_dir: Path, seed: int = 0) -> int:
    """Re-export ONNX from the last training's checkpoint (after an export-format change)."""
    import torch

    from magicmirror.translation.data import DataConfig
    from magicmirror.translation.export import export_models, write_styles
    from magicmirror.translation.serving import PACKAGED

    if not checkpoint.is_file():
        raise InputError(f"{checkpoint}: no training checkpoint (run `magicmirror train` first)")
    ck = torch.load(checkpoint, weights_only=False)
    out = out or (PACKAGED / model.name if model.name == "builtin" else checkpoint.parent)
    meta = json.loads((out / "meta.json").read_text()) if (out / "meta.json").is_file() else {
        "face_model": model.name, "mu_smo": 1e-3}
    data = cached_data(model, DataConfig(**meta["data"]) if "data" in meta else DataConfig(seed=seed), cache_dir)
    export_models(out, ck["vae_x"], ck["vae_y"], ck["id_y"], ck["g"], model.triangles, meta, data.caricature_expr)
    write_styles(out, model)
    print(f"weights written to {out}")
    return 0


def retrain_cyclegan(checkpoint: Path, model: FaceModel, args: argparse.Namespace, cache_dir: Path) -> int:
    """Train only G, F on the checkpoint's VAEs (after a CycleGAN loss change), then export."""
    import torch

    from magicmirror.translation.data import DataConfig
    from magicmirror.translation.training import TrainConfig, train_cyclegan

    if not checkpoint.is_file():
        raise InputError(f"{checkpoint}: no training checkpoint (run `magicmirror train` first)")
    ck = torch.load(checkpoint, weights_only=False)
    data = cached_data(model, DataConfig(seed=args.seed), cache_dir)
    config = TrainConfig(threads=args.threads, seed=args.seed, mu_pair=args.mu_pair, mu_ang=args.mu_ang)
    config.gan_epochs = max(1, round(config.gan_epochs * args.epoch_scale))
    torch.set_num_threads(config.threads)
    ck["g"], ck["f"], ck["log"]["cyclegan"] = train_cyclegan(model, ck["vae_x"], ck["vae_y"], data.regular,
                                                             data.caricature_expr, config)
    torch.save(ck, checkpoint)
    out = Path(args.out) if args.out else None
    export_checkpoint(checkpoint, model, out, cache_dir, args.seed)
    target = out or (Path(__file__).resolve().parents[1] / "data" / "translation" / model.name)
    if (target / "train_log.json").is_file():
        log = json.loads((target / "train_log.json").read_text())
        log["cyclegan"] = ck["log"]["cyclegan"]
        (target / "train_log.json").write_text(json.dumps(log, indent=1) + "\n")
    print(f"cyclegan retrained: {json.dumps(ck['log']['cyclegan'][-1])}")
    return 0


def run(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("torch") is None:
        raise InputError("training needs PyTorch, which `make run` does not install: "
                         "run `make train`, or `pip install -e '.[train]'`")
    from magicmirror.translation.data import DataConfig, DomainSet, TranslationData
    from magicmirror.translation.export import export_models, write_styles
    from magicmirror.translation.serving import PACKAGED, weights_dir_for
    from magicmirror.translation.training import TrainConfig, train_all

    settings = get_settings()
    model = resolve_face_model(args.face_model)
    checkpoint = settings.cache_dir / "translation" / model.name / "checkpoint.pt"
    if args.styles_only:
        out = Path(args.out) if args.out else weights_dir_for(model.name, settings.cache_dir)
        print(f"styles written to {write_styles(out, model)}")
        return 0
    if args.export_only:
        return export_checkpoint(checkpoint, model, Path(args.out) if args.out else None, settings.cache_dir, args.seed)
    if args.gan_only:
        return retrain_cyclegan(checkpoint, model, args, settings.cache_dir)
    dconf = DataConfig(seed=args.seed) if not args.quick else DataConfig(
        regular_identities=20, regular_expressions=10, caricature_base=200,
        caricature_expr_identities=20, caricature_expressions=8, test_identities=4, test_expressions=4)
    data = cached_data(model, dconf, settings.cache_dir)
    if args.caricatures:
        extra = load_caricature_folder(Path(args.caricatures), model.n_vertices)
        base = data.caricature
        data = TranslationData(data.regular, DomainSet(
            np.concatenate([base.vertices, extra]), np.concatenate([base.identity, np.full(len(extra), -1, np.int32)]),
            np.concatenate([base.expression, np.zeros((len(extra), base.expression.shape[1]), np.float32)])),
            data.caricature_expr, data.regular_test)
    scale = args.epoch_scale if not args.quick else 0.05
    tconf = TrainConfig(threads=args.threads, seed=args.seed, mu_pair=args.mu_pair, mu_ang=args.mu_ang)
    tconf.vae_epochs_x = max(1, round(tconf.vae_epochs_x * scale))
    tconf.vae_epochs_y = max(1, round(tconf.vae_epochs_y * scale))
    tconf.gan_epochs = max(1, round(tconf.gan_epochs * scale))
    out = Path(args.out) if args.out else (PACKAGED / model.name if model.name == "builtin"
                                           else settings.cache_dir / "translation" / model.name)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "train_log.json"

    def on_stage(stage: str, log: dict) -> None:
        log_path.write_text(json.dumps({"data": asdict(dconf), **log}, indent=1) + "\n")
        print(f"{stage} done: {json.dumps(log[stage][-1])}")

    trained = train_all(model, data, tconf, on_stage)
    save_checkpoint(trained, checkpoint)
    export_models(out, trained.vae_x, trained.vae_y, trained.id_y, trained.g, model.triangles,
                  {"face_model": model.name, "mu_smo": 1e-3, "data": asdict(dconf),
                   "final_losses": {k: trained.log[k][-1] for k in ("vae_x", "vae_y", "cyclegan")}},
                  data.caricature_expr)
    write_styles(out, model)
    print(f"weights written to {out}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("train", help="train the 3D style translation (VAE-CycleGAN) for a face model")
    p.add_argument("--face-model", default="builtin", help="builtin | ict | path to a pack .npz")
    p.add_argument("--caricatures", help="folder of registered caricature meshes (.obj/.ply/.npy) to add to Y")
    p.add_argument("--out", help="weights folder (default: shipped for builtin, the cache otherwise)")
    p.add_argument("--epoch-scale", type=float, default=1.0, help="multiply the default epoch counts")
    p.add_argument("--threads", type=int, default=1,
                   help="torch threads (1: on a shared 2-core machine 2 threads ran ~10× slower)")
    p.add_argument("--mu-pair", type=float, default=12.0,
                   help="weight of the contrastive loss (paper: 1; measured held-out identity consistency "
                        "0.89 at 1, 0.94 at 5, 0.97 at 12, expression transfer unchanged)")
    p.add_argument("--mu-ang", type=float, default=5.0, help="weight of the landmark-angle loss (paper: 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="tiny data and epochs (smoke test)")
    p.add_argument("--export-only", action="store_true", help="re-export ONNX from the last checkpoint")
    p.add_argument("--styles-only", action="store_true",
                   help="rewrite only the shape styles (styles.npz) of the weights folder")
    p.add_argument("--gan-only", action="store_true", help="retrain only the CycleGAN on the checkpoint's VAEs")
    p.set_defaults(func=run)
