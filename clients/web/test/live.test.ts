import { readFileSync } from "node:fs";
import { join } from "node:path";
import { describe, expect, it } from "vitest";
import { reconnectDelay } from "../src/live";
import { decodeServer } from "../src/proto";

describe("live session", () => {
  it("reconnects with a doubling delay, capped, then gives up", () => {
    expect([1, 2, 3, 4, 5, 6].map((n) => reconnectDelay(n))).toEqual([500, 1000, 2000, 4000, 8000, 8000]);
    expect(reconnectDelay(7)).toBeNull();
  });
  it("decodes the services' saved result and start messages", () => {
    const samples = join(__dirname, "../../../tests/unit/live/samples");
    const result = decodeServer(readFileSync(join(samples, "server_result.bin")));
    expect(result.case).toBe("result");
    if (result.case === "result") expect(result.value.rotation.length).toBe(9);
    const start = decodeServer(readFileSync(join(samples, "server_start.bin")));
    expect(start.case).toBe("start");
    if (start.case === "start") expect(start.value.blendshapeNames.length).toBeGreaterThan(0);
  });
});
