"""Loss terms of the VAE (Eqs. 11–16) and the latent CycleGAN (Eqs. 17–21), PyTorch."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as nnf

from magicmirror.translation.landmarks import polygon_angle_index


class LandmarkGather(torch.nn.Module):
    """(b, n, 3) vertices -> (b, m, 3) landmarks, barycentric in their triangles (index, weight (m, 3))."""

    def __init__(self, index: np.ndarray, weight: np.ndarray):
        super().__init__()
        self.register_buffer("index", torch.as_tensor(index, dtype=torch.long))
        self.register_buffer("weight", torch.as_tensor(weight, dtype=torch.float32))

    def forward(self, v: torch.Tensor) -> torch.Tensor:
        return (v[:, self.index] * self.weight[None, :, :, None]).sum(2)


def reconstruction_l1(recon: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Eq. 11: ‖x̂ − x‖₁ as a mean over coordinates (cm), so that the paper's μ_exp and μ_id
    balance it at any vertex count."""
    return (recon - target).abs().mean()


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """Eq. 12 against N(0, I), summed over the latent, averaged over the batch."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(1)).mean()


def landmark_expression(recon_lm: torch.Tensor, target_lm: torch.Tensor) -> torch.Tensor:
    """Eq. 13: mean over the L landmarks of the squared distance (cm²), averaged over the batch."""
    return (recon_lm - target_lm).pow(2).sum(-1).mean()


def identity_loss(feature: torch.Tensor, labels: torch.Tensor, classifier: torch.nn.Linear,
                  centres: torch.Tensor, mu_c: float) -> torch.Tensor:
    """Eq. 15: softmax cross-entropy + μ_c/2 ‖f − c_l‖² (center loss), averaged over the batch."""
    ce = nnf.cross_entropy(classifier(feature), labels)
    centre = 0.5 * (feature - centres[labels]).pow(2).sum(1).mean()
    return ce + mu_c * centre


_ANGLE_INDEX = tuple(torch.as_tensor(a) for a in polygon_angle_index())


def polygon_angles(landmarks: torch.Tensor) -> torch.Tensor:
    """Θ (Fig. 9 b): (b, 468, 3) landmarks -> (b, m) corner angles in radians (differentiable:
    the cosine is clamped inside (−1, 1) so acos has a finite gradient)."""
    p, c, n = _ANGLE_INDEX
    a = landmarks[:, p] - landmarks[:, c]
    b = landmarks[:, n] - landmarks[:, c]
    cos = (a * b).sum(-1) / (a.norm(dim=-1) * b.norm(dim=-1) + 1e-9)
    return torch.acos(cos.clamp(-1 + 1e-6, 1 - 1e-6))


def angle_loss(theta_out: torch.Tensor, theta_in: torch.Tensor) -> torch.Tensor:
    """Eq. 19: ‖Θ(out) − Θ(in)‖², averaged over the batch."""
    return (theta_out - theta_in).pow(2).sum(1).mean()


def within_identity(x: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """(b, d) rows minus the mean row of their identity label (b,): what varies within a person."""
    _, inverse = torch.unique(labels, return_inverse=True)
    sums = torch.zeros(int(inverse.max()) + 1, x.shape[1], dtype=x.dtype).index_add(0, inverse, x)
    counts = torch.bincount(inverse).to(x.dtype)[:, None]
    return x - (sums / counts)[inverse]


def angle_change_loss(theta_out: torch.Tensor, theta_in: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """Ours: Eq. 19 on the changes of Θ within each identity of the batch, so an expression
    changes the caricature's eye and mouth angles as it changes the input's (Eq. 19 alone matches
    the angles themselves, which the identity's exaggeration also moves)."""
    return angle_loss(within_identity(theta_out, labels), within_identity(theta_in, labels))


def off_subspace_loss(codes: torch.Tensor, labels: torch.Tensor, basis: torch.Tensor) -> torch.Tensor:
    """Ours: the part of the within-identity change of codes (b, d) outside the subspace spanned
    by basis (d, r) orthonormal: Ȳ's expression subspace, which serving keeps (anchoring)."""
    d = within_identity(codes, labels)
    return (d - (d @ basis) @ basis.T).pow(2).sum(1).mean()


def cycle_loss(back: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Eq. 18: ‖F(G(x̄)) − x̄‖₁ as a mean over code entries (CycleGAN's L1, so the paper's μ_cyc
    balances it against the adversarial term whatever the latent size)."""
    return (back - start).abs().mean()


def contrastive_cosine(codes: torch.Tensor, labels: torch.Tensor, tau: float) -> torch.Tensor:
    """Eq. 20 over all pairs i < j of the batch: cosine distance for same-identity pairs,
    max(τ − distance, 0) for the others. Each kind is averaged over its own pairs (ours): a batch
    of 10 identities × 5 shapes has 12× more different-identity pairs, which would otherwise
    drown the term that keeps one person's expressions together."""
    z = nnf.normalize(codes, dim=1)
    dist = 1 - z @ z.T
    upper = torch.triu(torch.ones_like(dist), diagonal=1)
    same = (labels[:, None] == labels[None, :]).float() * upper
    other = (1 - same) * upper
    pos = (same * dist).sum() / same.sum().clamp(min=1)
    neg = (other * (tau - dist).clamp(min=0)).sum() / other.sum().clamp(min=1)
    return pos + neg


def adversarial_generator(logits_fake: torch.Tensor) -> torch.Tensor:
    """Eq. 17, the generator's side (non-saturating form)."""
    return nnf.binary_cross_entropy_with_logits(logits_fake, torch.ones_like(logits_fake))


def adversarial_discriminator(logits_real: torch.Tensor, logits_fake: torch.Tensor) -> torch.Tensor:
    """Eq. 17, the discriminator's side."""
    return (nnf.binary_cross_entropy_with_logits(logits_real, torch.ones_like(logits_real))
            + nnf.binary_cross_entropy_with_logits(logits_fake, torch.zeros_like(logits_fake)))
