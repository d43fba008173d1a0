import { describe, expect, it } from "vitest";
import { applyFollow, followMap, gazeInfluences, restFace } from "../src/follow";

describe("follow map", () => {
  const extras = { followK: 2, followIndex: [0, 0, 1, 0, 0, 1], followWeight: [1, 0, 1, 0, 0.5, 0.5], followFaceCount: 2 };

  it("moves face vertices to the live ones and others by their weighted displacement", () => {
    const map = followMap(extras)!;
    const rest = Float32Array.from([0, 0, 0, 0.01, 0, 0, 0.005, 0.01, 0]);
    const faceRest = restFace(rest, [0, 1, 2], 2);
    expect(Array.from(faceRest)).toEqual(Array.from(rest.slice(0, 6)));
    const out = new Float32Array(9);
    applyFollow(out, rest, map, [0, 1, 0, 1, 1, 0], faceRest, 0.01); // both face vertices up 1 cm
    expect(out[1]).toBeCloseTo(0.01, 6);
    expect(out[3]).toBeCloseTo(0.01, 6);
    expect(out[7]).toBeCloseTo(0.02, 6); // the follower moved with them
    expect(out[6]).toBeCloseTo(0.005, 6);
  });

  it("is absent for a face-only GLB and gaze picks only eyeLook weights", () => {
    expect(followMap({})).toBeNull();
    expect(gazeInfluences(["eyeLookOut_L", "jawOpen"], ["jawOpen", "eyeLookOut_L"], [0.7, 0.4])).toEqual([0.4, 0]);
  });
});
