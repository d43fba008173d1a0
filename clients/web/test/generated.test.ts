// The generated types are current: regenerated from openapi.json (openapi-typescript) and proto/
// (buf + protoc-gen-es) into a temporary folder, they equal the committed src/gen.
// tests/unit/services/test_openapi_current.py checks openapi.json against the gateway itself.
import { execFileSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { afterAll, describe, expect, it } from "vitest";

const root = join(__dirname, "..");
const bin = (name: string) => join(root, "node_modules", ".bin", name);
const tmp = mkdtempSync(join(tmpdir(), "mm-gen-"));
afterAll(() => rmSync(tmp, { recursive: true, force: true }));

describe("generated client code (npm run gen)", () => {
  it("src/gen/openapi.ts is current with openapi.json", () => {
    execFileSync(bin("openapi-typescript"), ["openapi.json", "-o", join(tmp, "openapi.ts")], { cwd: root, stdio: "pipe" });
    expect(readFileSync(join(tmp, "openapi.ts"), "utf8")).toBe(readFileSync(join(root, "src/gen/openapi.ts"), "utf8"));
  }, 60_000);
  it("src/gen/magicmirror/v1/live_pb.ts is current with proto/", () => {
    execFileSync(bin("buf"), ["generate", "-o", tmp], { cwd: root, stdio: "pipe" });
    const rel = "src/gen/magicmirror/v1/live_pb.ts";
    expect(readFileSync(join(tmp, rel), "utf8")).toBe(readFileSync(join(root, rel), "utf8"));
  }, 60_000);
});
