"""The translation service (split deployment): owns sessions whose translation is 'service' and
turns tracked regular meshes into caricature meshes with per-session latent smoothing.
`python -m services.translation`."""
