// Guided webcam capture: which view to ask for next, and whether the current head pose matches it.

export interface ViewTarget {
  name: string;
  prompt: string;
  yaw: number; // degrees, + = subject turns to their left (face seen turning to the image's right)
  pitch: number; // degrees, + = looking up
}

export const VIEW_TARGETS: ViewTarget[] = [
  { name: "front", prompt: "Look straight at the camera", yaw: 0, pitch: 0 },
  { name: "left", prompt: "Turn your head to your left", yaw: 25, pitch: 0 },
  { name: "right", prompt: "Turn your head to your right", yaw: -25, pitch: 0 },
  { name: "up", prompt: "Tilt your head up", yaw: 0, pitch: 15 },
  { name: "down", prompt: "Tilt your head down", yaw: 0, pitch: -15 },
];

/** True when the measured pose is within `tolerance` degrees of the target on both axes. */
export function poseMatches(target: ViewTarget, yaw: number, pitch: number, tolerance = 10): boolean {
  return Math.abs(yaw - target.yaw) <= tolerance && Math.abs(pitch - target.pitch) <= tolerance;
}

/** Euler yaw/pitch (degrees) from a row-major 3x3 model->camera rotation (OpenCV camera). */
export function yawPitchFromRotation(r: ArrayLike<number>): { yaw: number; pitch: number } {
  // Model +Z (out of the face) in camera coordinates is the third column; frontal = (0, 0, -1).
  const fx = r[2], fy = r[5], fz = r[8];
  const yaw = (Math.atan2(fx, -fz) * 180) / Math.PI;
  const pitch = (Math.atan2(-fy, Math.hypot(fx, fz)) * 180) / Math.PI;
  return { yaw, pitch };
}
