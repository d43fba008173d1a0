"""Training of the VAE-CycleGAN (paper 5.2.2–5.2.3): two mesh VAEs, then the latent CycleGAN.

Pure with respect to files: arrays and a config in, trained modules and a loss log out. The CLI
(magicmirror.cli.train) generates or loads the data, caches it, and exports the result.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
from tqdm import tqdm

from magicmirror.facemodel.pack import FaceModel
from magicmirror.translation import losses as L
from magicmirror.translation.anchoring import expression_basis
from magicmirror.translation.data import DomainSet, TranslationData
from magicmirror.translation.hierarchy import build_hierarchy
from magicmirror.translation.landmarks import EXPRESSION_LANDMARKS, landmark_gather
from magicmirror.translation.networks import (
    IdentityHead,
    LatentMap,
    MeshDiscriminator,
    MeshVAE,
    ShapeMap,
)


@dataclass
class TrainConfig:
    """Weights from the paper (6.1) unless noted; μ_c and τ are ours (the paper gives no values)."""

    vae_epochs_x: int = 8
    vae_epochs_y: int = 5
    gan_epochs: int = 10
    batch: int = 50
    lr: float = 1e-4
    vae_lr: float = 1e-3         # ours: lr 1e-4 converges too slowly for a 30-minute CPU budget
    latent_x: int = 200
    latent_y: int = 350
    cheb_k: int = 4              # ours: K = 6 costs 1.6× the time for no measured gain
    channels: tuple[int, ...] = (8, 32, 64)   # ours: 8 at the full-resolution level halves the cost
    mu_kl: float = 1e-5
    mu_exp: float = 5.0
    mu_id: float = 1.0
    mu_c: float = 0.1
    mu_cyc: float = 10.0
    mu_ang: float = 5.0
    mu_pair: float = 1.0
    tau: float = 0.5
    # ours: Eq. 19 on the within-identity changes of Θ (losses.angle_change_loss), and G's
    # within-identity code changes kept inside Ȳ's expression subspace, which serving's anchoring
    # keeps (losses.off_subspace_loss). Measured on held-out builtin identities: the
    # expression-change correlation 0.869 -> 0.915 at (5, 1), 0.938 at (20, 5), identity 0.998.
    mu_dang: float = 20.0
    mu_esub: float = 5.0
    use_exp: bool = True
    use_ang: bool = True
    use_pair: bool = True
    ids_per_batch: int = 10
    pca_init: bool = True        # ours: start the VAEs as PCA (networks.MeshVAE.init_linear_paths)
    proxy_max_vertices: int = 1000  # ours: the networks run on the first level this small (MeshVAE)
    seed: int = 0
    threads: int = 2
    progress: bool = True


@dataclass
class TrainedModels:
    vae_x: MeshVAE
    vae_y: MeshVAE
    id_y: IdentityHead
    g: LatentMap
    f: LatentMap
    config: TrainConfig
    log: dict = field(default_factory=dict)


def _scale(vertices: np.ndarray, mean: np.ndarray) -> float:
    return float(np.sqrt(((vertices - mean) ** 2).mean()) + 1e-6)


def _lm_module(model: FaceModel) -> L.LandmarkGather:
    return L.LandmarkGather(*landmark_gather(model.triangles, model.landmark_triangles,
                                             model.landmark_barycentric))


def grouped_batches(labels: np.ndarray, batch: int, ids_per_batch: int,
                    rng: np.random.Generator) -> list[np.ndarray]:
    """One epoch of index batches, each `ids_per_batch` identities × batch/ids_per_batch shapes,
    so that the contrastive and center losses see same-identity pairs."""
    ids = np.unique(labels)
    per = max(1, batch // ids_per_batch)
    members = {i: np.flatnonzero(labels == i) for i in ids}
    out = []
    for _ in range(max(1, len(labels) // batch)):
        chosen = rng.choice(ids, size=min(ids_per_batch, len(ids)), replace=False)
        out.append(np.concatenate([rng.choice(members[i], per, replace=len(members[i]) < per)
                                   for i in chosen]))
    return out


def _bar(iterable, desc: str, config: TrainConfig):
    return tqdm(iterable, desc=desc, disable=not config.progress, leave=False, dynamic_ncols=True)


def train_vae(model: FaceModel, vertices: np.ndarray, labels: np.ndarray, latent: int,
              epochs: int, config: TrainConfig, name: str) -> tuple[MeshVAE, IdentityHead, list[dict]]:
    """Train one VAE with L_VAE* (Eq. 16). labels (m,) int: identity, −1 where unlabelled (those
    shapes get no L_id). Returns the VAE, its identity head and per-epoch mean losses."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    mean = vertices.mean(0)
    hierarchy = build_hierarchy(model.neutral, model.triangles)
    vae = MeshVAE(hierarchy, mean, _scale(vertices, mean), latent, config.channels, config.cheb_k,
                  proxy_level=hierarchy.proxy_level(config.proxy_max_vertices))
    if config.pca_init:
        vae.init_linear_paths(vertices[rng.permutation(len(vertices))[:4000]])
    lab = labels[labels >= 0]
    remap = np.full(labels.max(initial=0) + 1, -1, np.int64)
    remap[np.unique(lab)] = np.arange(len(np.unique(lab)))
    head = IdentityHead(latent, max(1, len(np.unique(lab))))
    lm = _lm_module(model)
    which = torch.as_tensor(EXPRESSION_LANDMARKS)
    skips = [vae.enc_skip.weight, vae.dec_skip.weight]
    rest = [p for p in vae.parameters() if all(p is not q for q in skips)] + list(head.parameters())
    # Adam moves every weight by ~lr a step: the PCA paths get a small rate so they stay precise.
    opt = torch.optim.Adam([{"params": rest}, {"params": skips, "lr": config.vae_lr * 0.01}], lr=config.vae_lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs))
    data = torch.from_numpy(vertices)
    ids = torch.from_numpy(np.where(labels >= 0, remap[np.maximum(labels, 0)], -1))
    log = []
    for epoch in range(epochs):
        vae.train()
        sums: dict[str, float] = {}
        order = rng.permutation(len(data))
        steps = [order[i:i + config.batch] for i in range(0, len(order), config.batch)]
        for idx in _bar(steps, f"{name} epoch {epoch + 1}/{epochs}", config):
            x, y = data[idx], ids[idx]
            recon, mu, logvar = vae(x)
            terms = {"rec": L.reconstruction_l1(recon, x), "kl": L.kl_divergence(mu, logvar)}
            if config.use_exp:
                terms["exp"] = L.landmark_expression(lm(recon)[:, which], lm(x)[:, which])
            has = y >= 0
            if bool(has.any()):
                terms["id"] = L.identity_loss(head(mu[has]), y[has], head.classifier, head.centres,
                                              config.mu_c)
            total = (terms["rec"] + config.mu_kl * terms["kl"] + config.mu_exp * terms.get("exp", 0)
                     + config.mu_id * terms.get("id", 0))
            opt.zero_grad()
            total.backward()
            opt.step()
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v.item() * len(idx)
        sched.step()
        log.append({"epoch": epoch + 1, **{k: v / len(data) for k, v in sums.items()}})
    vae.eval()
    head.eval()
    return vae, head, log


@torch.no_grad()
def encode_all(vae: MeshVAE, vertices: np.ndarray, batch: int = 500) -> np.ndarray:
    """(m, n, 3) cm -> (m, latent) float32 posterior means."""
    return np.concatenate([vae.encode(torch.from_numpy(vertices[i:i + batch]))[0].numpy()
                           for i in range(0, len(vertices), batch)])


def _freeze(module: torch.nn.Module) -> None:
    for p in module.parameters():
        p.requires_grad_(False)


def train_cyclegan(model: FaceModel, vae_x: MeshVAE, vae_y: MeshVAE, regular: DomainSet,
                   caricature: DomainSet, config: TrainConfig) -> tuple[LatentMap, LatentMap, list[dict]]:
    """Train G, F with Eq. 21 on frozen VAEs. caricature: the labelled (augmented) Y set."""
    torch.manual_seed(config.seed + 1)
    rng = np.random.default_rng(config.seed + 1)
    _freeze(vae_x)
    _freeze(vae_y)
    hierarchy = build_hierarchy(model.neutral, model.triangles)
    g, f = LatentMap(config.latent_x, config.latent_y), LatentMap(config.latent_y, config.latent_x)
    proxy = getattr(vae_y, "proxy_level", 0)  # the level the VAEs were built on (0: pickled before it)
    disc_y = MeshDiscriminator(hierarchy, vae_y.mean.numpy(), float(vae_y.scale), proxy_level=proxy)
    disc_x = MeshDiscriminator(hierarchy, vae_x.mean.numpy(), float(vae_x.scale), proxy_level=proxy)
    lm = _lm_module(model)
    with torch.no_grad():
        theta_x = torch.cat([L.polygon_angles(lm(torch.from_numpy(regular.vertices[i:i + 1000])))
                             for i in range(0, len(regular), 1000)])
        theta_y = torch.cat([L.polygon_angles(lm(torch.from_numpy(caricature.vertices[i:i + 1000])))
                             for i in range(0, len(caricature), 1000)])
    zx = torch.from_numpy(encode_all(vae_x, regular.vertices))
    zy = torch.from_numpy(encode_all(vae_y, caricature.vertices))
    lx, ly = torch.from_numpy(regular.identity.astype(np.int64)), torch.from_numpy(caricature.identity.astype(np.int64))
    basis = torch.from_numpy(expression_basis(zy.numpy(), caricature.identity))  # as export_models' serving.npz
    opt_g = torch.optim.Adam(list(g.parameters()) + list(f.parameters()), lr=config.lr, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(list(disc_x.parameters()) + list(disc_y.parameters()), lr=config.lr,
                             betas=(0.5, 0.999))
    log = []
    for epoch in range(config.gan_epochs):
        bx = grouped_batches(regular.identity, config.batch, config.ids_per_batch, rng)
        by = grouped_batches(caricature.identity, config.batch, config.ids_per_batch, rng)
        sums: dict[str, float] = {}
        for ix, iy in _bar(list(zip(bx, by, strict=False)), f"cyclegan epoch {epoch + 1}/{config.gan_epochs}", config):
            terms = _gan_step(vae_x, vae_y, g, f, disc_x, disc_y, lm, opt_g, opt_d, config,
                              zx[ix], zy[iy], lx[ix], ly[iy], theta_x[ix], theta_y[iy], basis)
            for k, v in terms.items():
                sums[k] = sums.get(k, 0.0) + v
        log.append({"epoch": epoch + 1, **{k: v / max(1, len(bx)) for k, v in sums.items()}})
    g.eval()
    f.eval()
    return g, f, log


def _gan_step(vae_x, vae_y, g, f, disc_x, disc_y, lm, opt_g, opt_d, config: TrainConfig,
              zx, zy, lx, ly, theta_x, theta_y, basis) -> dict[str, float]:
    gx, fy = g(zx), f(zy)
    mesh_y, mesh_x = vae_y.decode(gx), vae_x.decode(fy)
    terms = {
        "adv": L.adversarial_generator(disc_y(mesh_y)) + L.adversarial_generator(disc_x(mesh_x)),
        "cyc": L.cycle_loss(f(gx), zx) + L.cycle_loss(g(fy), zy),
    }
    if config.use_ang:
        th_y, th_x = L.polygon_angles(lm(mesh_y)), L.polygon_angles(lm(mesh_x))
        terms["ang"] = L.angle_loss(th_y, theta_x) + L.angle_loss(th_x, theta_y)
        if config.mu_dang:
            terms["dang"] = L.angle_change_loss(th_y, theta_x, lx) + L.angle_change_loss(th_x, theta_y, ly)
    if config.mu_esub:
        terms["esub"] = L.off_subspace_loss(gx, lx, basis)
    if config.use_pair:
        terms["pair"] = (L.contrastive_cosine(gx, lx, config.tau)
                         + L.contrastive_cosine(fy, ly, config.tau))
    total = (terms["adv"] + config.mu_cyc * terms["cyc"] + config.mu_ang * terms.get("ang", 0)
             + config.mu_pair * terms.get("pair", 0) + config.mu_dang * terms.get("dang", 0)
             + config.mu_esub * terms.get("esub", 0))
    opt_g.zero_grad()
    total.backward()
    opt_g.step()
    with torch.no_grad():
        real_y, real_x = vae_y.decode(zy), vae_x.decode(zx)
    d = (L.adversarial_discriminator(disc_y(real_y), disc_y(mesh_y.detach()))
         + L.adversarial_discriminator(disc_x(real_x), disc_x(mesh_x.detach())))
    opt_d.zero_grad()
    d.backward()
    opt_d.step()
    return {**{k: float(v.detach()) for k, v in terms.items()}, "disc": float(d.detach())}


def train_all(model: FaceModel, data: TranslationData, config: TrainConfig,
              on_stage: Callable[[str, dict], None] | None = None) -> TrainedModels:
    """Both VAEs, then the CycleGAN. on_stage(name, log) is called after each stage (the CLI
    writes the JSON loss log there, so an interrupted run keeps what it measured)."""
    torch.set_num_threads(config.threads)
    log: dict = {"config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()}}
    t = time.perf_counter()
    vae_x, _, log["vae_x"] = train_vae(model, data.regular.vertices, data.regular.identity,
                                       config.latent_x, config.vae_epochs_x, config, "vae X")
    log["seconds_vae_x"] = time.perf_counter() - t
    if on_stage:
        on_stage("vae_x", log)
    y_vertices = np.concatenate([data.caricature.vertices, data.caricature_expr.vertices])
    y_labels = np.concatenate([np.full(len(data.caricature), -1, np.int32), data.caricature_expr.identity])
    t = time.perf_counter()
    vae_y, id_y, log["vae_y"] = train_vae(model, y_vertices, y_labels, config.latent_y,
                                          config.vae_epochs_y, config, "vae Y")
    log["seconds_vae_y"] = time.perf_counter() - t
    if on_stage:
        on_stage("vae_y", log)
    t = time.perf_counter()
    g, f, log["cyclegan"] = train_cyclegan(model, vae_x, vae_y, data.regular, data.caricature_expr, config)
    log["seconds_cyclegan"] = time.perf_counter() - t
    if on_stage:
        on_stage("cyclegan", log)
    return TrainedModels(vae_x, vae_y, id_y, g, f, config, log)


def train_shape_cyclegan(model: FaceModel, vae_x: MeshVAE, vae_y: MeshVAE, regular: DomainSet,
                         caricature: DomainSet, config: TrainConfig) -> tuple[ShapeMap, list[dict]]:
    """The 6.2 ablation: the same CycleGAN losses with G, F acting on vertex coordinates (no VAE
    embedding). The VAEs only lend their normalization. Returns G and the loss log."""
    torch.manual_seed(config.seed + 2)
    rng = np.random.default_rng(config.seed + 2)
    hierarchy = build_hierarchy(model.neutral, model.triangles)
    scale = float(vae_y.scale)
    mx, my = vae_x.mean.numpy(), vae_y.mean.numpy()
    g, f = ShapeMap(mx, my, scale), ShapeMap(my, mx, scale)
    proxy = getattr(vae_y, "proxy_level", 0)
    disc_y = MeshDiscriminator(hierarchy, my, scale, proxy_level=proxy)
    disc_x = MeshDiscriminator(hierarchy, mx, scale, proxy_level=proxy)
    lm = _lm_module(model)
    vx, vy = torch.from_numpy(regular.vertices), torch.from_numpy(caricature.vertices)
    lx, ly = torch.from_numpy(regular.identity.astype(np.int64)), torch.from_numpy(caricature.identity.astype(np.int64))
    opt_g = torch.optim.Adam(list(g.parameters()) + list(f.parameters()), lr=config.lr, betas=(0.5, 0.999))
    opt_d = torch.optim.Adam(list(disc_x.parameters()) + list(disc_y.parameters()), lr=config.lr, betas=(0.5, 0.999))
    log = []
    for epoch in range(config.gan_epochs):
        bx = grouped_batches(regular.identity, config.batch, config.ids_per_batch, rng)
        by = grouped_batches(caricature.identity, config.batch, config.ids_per_batch, rng)
        sums: dict[str, float] = {}
        for ix, iy in _bar(list(zip(bx, by, strict=False)), f"shape cyclegan {epoch + 1}/{config.gan_epochs}", config):
            x, y = vx[ix], vy[iy]
            gx, fy = g(x), f(y)
            terms = {"adv": L.adversarial_generator(disc_y(gx)) + L.adversarial_generator(disc_x(fy)),
                     "cyc": ((f(gx) - x).abs().mean() + (g(fy) - y).abs().mean()) / scale,
                     "ang": (L.angle_loss(L.polygon_angles(lm(gx)), L.polygon_angles(lm(x)))
                             + L.angle_loss(L.polygon_angles(lm(fy)), L.polygon_angles(lm(y)))),
                     "pair": (L.contrastive_cosine((gx - g.mean_out).flatten(1), lx[ix], config.tau)
                              + L.contrastive_cosine((fy - f.mean_out).flatten(1), ly[iy], config.tau))}
            total = (
                terms["adv"]
                + config.mu_cyc * terms["cyc"]
                + config.mu_ang * terms["ang"]
                + config.mu_pair * terms["pair"]
            )
            opt_g.zero_grad()
            total.backward()
            opt_g.step()
            d = (L.adversarial_discriminator(disc_y(y), disc_y(gx.detach()))
                 + L.adversarial_discriminator(disc_x(x), disc_x(fy.detach())))
            opt_d.zero_grad()
            d.backward()
            opt_d.step()
            for k, v in {**terms, "disc": d}.items():
                sums[k] = sums.get(k, 0.0) + v.item()
        log.append({"epoch": epoch + 1, **{k: v / max(1, len(bx)) for k, v in sums.items()}})
    g.eval()
    return g, log
