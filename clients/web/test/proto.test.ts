import { create, fromBinary, toBinary } from "@bufbuild/protobuf";
import { describe, expect, it } from "vitest";
import { ClientMessageSchema, ServerMessageSchema } from "../src/gen/magicmirror/v1/live_pb";
import {
  decodeServer, decodeVertices, downscaledSize, encodeControl, encodeFrame, halfToFloat, Mode, VertexEncoding,
} from "../src/proto";

describe("live wire format", () => {
  it("encodes a frame the schema decodes back", () => {
    const msg = fromBinary(ClientMessageSchema, encodeFrame(7, 123456, new Uint8Array([0xff, 0xd8, 1, 2]), 640, 480)).msg;
    expect(msg.case).toBe("frame");
    if (msg.case !== "frame") return;
    expect(msg.value.seq).toBe(7);
    expect(msg.value.captureTsMs).toBe(123456n);
    expect(msg.value.width).toBe(640);
    expect(Array.from(msg.value.image)).toEqual([0xff, 0xd8, 1, 2]);
  });
  it("sends a reduced image with the camera frame's size, as the service offers", () => {
    expect(downscaledSize(400, 300, 0)).toEqual([400, 300]);
    expect(downscaledSize(400, 300, 1.5)).toEqual([267, 200]);
    const msg = fromBinary(ClientMessageSchema,
      encodeFrame(8, 1, new Uint8Array([0xff, 0xd8]), 267, 200, 400, 300)).msg;
    expect(msg.case === "frame" && [msg.value.width, msg.value.frameWidth, msg.value.frameHeight])
      .toEqual([267, 400, 300]);
  });
  it("encodes a control message, with calibrate when asked", () => {
    const msg = fromBinary(ClientMessageSchema, encodeControl(1.5, Mode.CARICATURE, true)).msg;
    expect(msg.case).toBe("control");
    if (msg.case !== "control") return;
    expect(msg.value.strength).toBeCloseTo(1.5);
    expect(msg.value.mode).toBe(2);
    expect(msg.value.calibrate).toBe(true);
    const styled = fromBinary(ClientMessageSchema, encodeControl(1, Mode.CARICATURE, false, "big_head")).msg;
    expect(styled.case === "control" && styled.value.shapeStyle).toBe("big_head");
  });
  it("decodes float32 and float16 vertices", () => {
    const f = new Float32Array([1.5, -2.25, 3]);
    expect(Array.from(decodeVertices(new Uint8Array(f.buffer), VertexEncoding.VERTEX_FLOAT32))).toEqual([1.5, -2.25, 3]);
    const half = new Uint8Array([0x00, 0x3e, 0x80, 0xc0]); // 0x3e00 = 1.5, 0xc080 = -2.25, little-endian
    expect(Array.from(decodeVertices(half, VertexEncoding.VERTEX_FLOAT16))).toEqual([1.5, -2.25]);
    expect(halfToFloat(0x7c00)).toBe(Infinity);
  });
  it("decodes a server result with its vertices", () => {
    const verts = new Float32Array([0.5, 1, 2]);
    const enc = toBinary(ServerMessageSchema, create(ServerMessageSchema, { msg: { case: "result", value: {
      seq: 3, rotation: [1, 0, 0, 0, -1, 0, 0, 0, -1], vertices: new Uint8Array(verts.buffer), vertexEncoding: 1,
    } } }));
    const msg = decodeServer(enc);
    expect(msg.case).toBe("result");
    if (msg.case !== "result") return;
    expect(msg.value.seq).toBe(3);
    expect(Array.from(decodeVertices(msg.value.vertices, msg.value.vertexEncoding))).toEqual([0.5, 1, 2]);
  });
});
