"""Magic Mirror: photos and live video to an animated, textured 3D caricature.

This package is the library: science and formats, no Redis, web framework or service settings.
The services that serve it, and the platform they share (Redis, jobs, storage, live runtime),
live in services/.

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
  live/           one live session's pipeline: wire messages, frame dropping, named steps
  proto_gen/      Python code generated from proto/ (`make proto`), shared with services/
  cli/            the `magicmirror` command
"""

__version__ = "0.1.0"
