import { describe, expect, it } from "vitest";
import { ClientMessage, decodeVertices, encodeControl, encodeFrame, halfToFloat, ServerMessage, VertexEncoding } from "../src/proto";

describe("live wire format", () => {
  it("encodes a frame the schema decodes back", () => {
    const bytes = encodeFrame(7, 123456, new Uint8Array([0xff, 0xd8, 1, 2]), 640, 480);
    const msg = ClientMessage.decode(bytes) as unknown as { frame: { seq: number; width: number; image: Uint8Array } };
    expect(msg.frame.seq).toBe(7);
    expect(msg.frame.width).toBe(640);
    expect(Array.from(msg.frame.image)).toEqual([0xff, 0xd8, 1, 2]);
  });
  it("encodes a control message", () => {
    const msg = ClientMessage.decode(encodeControl(1.5, 2)) as unknown as { control: { strength: number; mode: number } };
    expect(msg.control.strength).toBeCloseTo(1.5);
    expect(msg.control.mode).toBe(2);
    const calibrate = ClientMessage.decode(encodeControl(1, 2, true)) as unknown as { control: { calibrate: boolean } };
    expect(calibrate.control.calibrate).toBe(true);
    const styled = ClientMessage.decode(encodeControl(1, 2, false, "big_head")) as unknown as { control: { shape_style: string } };
    expect(styled.control.shape_style).toBe("big_head");
  });
  it("decodes float32 and float16 vertices", () => {
    const f = new Float32Array([1.5, -2.25, 3]);
    expect(Array.from(decodeVertices(new Uint8Array(f.buffer), VertexEncoding.FLOAT32))).toEqual([1.5, -2.25, 3]);
    const half = new Uint8Array([0x00, 0x3e, 0x80, 0xc0]); // 0x3e00 = 1.5, 0xc080 = -2.25, little-endian
    expect(Array.from(decodeVertices(half, VertexEncoding.FLOAT16))).toEqual([1.5, -2.25]);
    expect(halfToFloat(0x7c00)).toBe(Infinity);
  });
  it("decodes a server result with its vertices", () => {
    const verts = new Float32Array([0.5, 1, 2]);
    const enc = ServerMessage.encode(ServerMessage.create({
      result: { seq: 3, rotation: [1, 0, 0, 0, -1, 0, 0, 0, -1], vertices: new Uint8Array(verts.buffer), vertex_encoding: 1 },
    })).finish();
    const msg = ServerMessage.decode(enc) as unknown as { result: { seq: number; vertices: Uint8Array } };
    expect(msg.result.seq).toBe(3);
    expect(Array.from(decodeVertices(msg.result.vertices, 1))).toEqual([0.5, 1, 2]);
  });
});
