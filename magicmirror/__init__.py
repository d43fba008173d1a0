"""Magic Mirror: photos and live video to an animated, textured 3D caricature.

Library layout (each a package of small, pure modules unless noted):
  media/          safe decoding of user images and videos (the only file I/O at the edge)
  assets/         third-party model files: fetched from package wheels, checksummed, cached
  perception/     face detection, 468 dense 3D landmarks, video-mode ROI tracking, head pose
  facemodel/      face-model packs (builtin 468-vertex, ICT-FaceKit), ARKit names
  reconstruction/ static modeling: coarse fit, refinement, Laplacian deformation, blendshapes
  texture/        UV, projection, stylization, graph-cut fusion, Poisson integration, renders
  tracking/       per-frame pose and blendshape weights (shooting lasso)
  translation/    mesh VAEs, latent CycleGAN, smoothing, ONNX serving
  formats/        GLB / OBJ / JSON writers
  infra/          Redis (embedded server), job queue, storage, session streams
  cli/            the `magicmirror` command
"""

__version__ = "0.1.0"
