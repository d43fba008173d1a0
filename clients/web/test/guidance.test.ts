import { describe, expect, it } from "vitest";
import { poseMatches, VIEW_TARGETS, yawPitchFromRotation } from "../src/guidance";

const rotY = (deg: number) => {
  // Model->camera for a frontal face diag(1,-1,-1), after the head turns by `deg` about model +Y.
  const a = (deg * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a);
  const turn = [c, 0, s, 0, 1, 0, -s, 0, c];
  const front = [1, 0, 0, 0, -1, 0, 0, 0, -1];
  const out = new Array(9).fill(0);
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) out[i * 3 + j] += front[i * 3 + k] * turn[k * 3 + j];
  return out;
};

describe("yawPitchFromRotation", () => {
  it("is zero for a frontal face", () => {
    const { yaw, pitch } = yawPitchFromRotation([1, 0, 0, 0, -1, 0, 0, 0, -1]);
    expect(Math.abs(yaw)).toBeLessThan(1e-9);
    expect(Math.abs(pitch)).toBeLessThan(1e-9);
  });
  it("recovers a turn to the subject's left as positive yaw", () => {
    expect(yawPitchFromRotation(rotY(25)).yaw).toBeCloseTo(25, 6);
    expect(yawPitchFromRotation(rotY(-30)).yaw).toBeCloseTo(-30, 6);
  });
});

describe("poseMatches", () => {
  it("accepts a pose near the target and refuses one far from it", () => {
    const left = VIEW_TARGETS.find((t) => t.name === "left")!;
    expect(poseMatches(left, 22, 3)).toBe(true);
    expect(poseMatches(left, 0, 0)).toBe(false);
  });
});
