import { describe, expect, it } from "vitest";
import { canonicalName, presetWeights } from "../src/presets";

describe("expression presets", () => {
  it("match either left/right spelling", () => {
    expect(canonicalName("eyeBlinkLeft")).toBe(canonicalName("eyeBlink_L"));
    expect(canonicalName("mouthSmileRight")).toBe("mouthsmile_r");
  });
  it("give one weight per target, zero for the ones a preset leaves alone", () => {
    const names = ["jawOpen", "eyeBlinkLeft", "eyeBlinkRight", "mouthSmile_L"];
    expect(presetWeights("wink", names)).toEqual([0, 1, 0, 0.3]);
    expect(presetWeights("jawOpen", names)).toEqual([1, 0, 0, 0]);
    expect(presetWeights("neutral", names)).toEqual([0, 0, 0, 0]);
  });
});
