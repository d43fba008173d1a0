import { describe, expect, it } from "vitest";
import { FramePacer, LatencyWindow, PresentQueue, RateMeter } from "../src/metrics";

describe("RateMeter", () => {
  it("measures 30 results per second", () => {
    const m = new RateMeter(2000);
    for (let i = 0; i <= 60; i++) m.tick(i * (1000 / 30));
    expect(m.rate(2000)).toBeCloseTo(30, 0);
  });
  it("forgets results older than its window", () => {
    const m = new RateMeter(1000);
    for (let i = 0; i < 10; i++) m.tick(i * 10);
    expect(m.rate(5000)).toBe(0);
  });
});

describe("LatencyWindow", () => {
  it("gives nearest-rank percentiles of the last samples", () => {
    const w = new LatencyWindow(100);
    for (let i = 1; i <= 100; i++) w.add(i);
    expect(w.percentile(50)).toBe(50);
    expect(w.percentile(95)).toBe(95);
    w.add(1000);
    expect(w.percentile(100)).toBe(1000);
  });
});

describe("FramePacer", () => {
  it("holds frames while two are in flight and settles older ones with a newer result", () => {
    const p = new FramePacer(2, 1000);
    p.sent(1, 0);
    p.sent(2, 10);
    expect(p.canSend(20)).toBe(false);
    p.received(2);
    expect(p.canSend(30)).toBe(true);
  });
  it("gives up on frames whose results never came", () => {
    const p = new FramePacer(1, 500);
    p.sent(1, 0);
    expect(p.canSend(100)).toBe(false);
    expect(p.canSend(600)).toBe(true);
  });
});

describe("PresentQueue", () => {
  it("hands out results one at a time, oldest first", () => {
    const q = new PresentQueue<number>(2);
    q.push(1);
    q.push(2);
    expect(q.take()).toBe(1);
    expect(q.size).toBe(1);
    expect(q.take()).toBe(2);
    expect(q.take()).toBeUndefined();
  });
  it("drops the oldest past its depth, so the screen never lags far behind", () => {
    const q = new PresentQueue<number>(2);
    for (let i = 1; i <= 5; i++) q.push(i);
    expect([q.take(), q.take(), q.take()]).toEqual([4, 5, undefined]);
    expect(q.dropped).toBe(3);
  });
});
