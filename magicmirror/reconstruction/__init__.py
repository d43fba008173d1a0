"""Static modeling: photos' landmarks -> personalized neutral mesh b0 and its blendshapes (paper 4.1).

static_modeling.reconstruct() runs the steps; each step is its own module:
coarse_fit (identity, poses, focal to landmarks), lighting (Eq. 1, SH + albedo), visibility,
displacement (Eq. 2, Gauss-Newton), bundle_adjustment (Eq. 3, sparse least squares),
laplacian_deformation, deformation_transfer (Sumner & Popović), input_checks (bad input);
camera.ViewCamera is the camera contract shared with the texture stage.
"""

from magicmirror.reconstruction.camera import ViewCamera

__all__ = ["ViewCamera"]
