import { describe, expect, it } from "vitest";
import { Api, ApiError } from "../src/api";

const respond = (status: number, body: unknown) => async () =>
  new Response(JSON.stringify(body), { status, headers: { "content-type": "application/json" } });

describe("Api", () => {
  it("sends the key and returns JSON", async () => {
    let seen = "";
    const api = new Api("k1", "", (async (_u: RequestInfo | URL, init?: RequestInit) => {
      seen = new Headers(init?.headers).get("X-API-Key") ?? "";
      return new Response(JSON.stringify({ avatars: [{ avatar_id: "a", state: "ready", assets: [] }] }));
    }) as typeof fetch);
    const list = await api.listAvatars();
    expect(seen).toBe("k1");
    expect(list[0].avatar_id).toBe("a");
  });
  it("turns the server's detail into the error message", async () => {
    const api = new Api("k", "", respond(422, { detail: "photo 3 (c.jpg): no face found" }) as typeof fetch);
    await expect(api.getJob("x")).rejects.toThrow("photo 3 (c.jpg): no face found");
  });
  it("says the key was refused on 401 without a detail", async () => {
    const api = new Api("k", "", respond(401, {}) as typeof fetch);
    await expect(api.getJob("x")).rejects.toThrow(/API key was refused/);
  });
  it("says the server is unreachable when fetch fails", async () => {
    const api = new Api("k", "", (async () => { throw new TypeError("fetch failed"); }) as typeof fetch);
    const err = await api.getJob("x").catch((e) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect(err.message).toMatch(/unreachable/);
  });
  it("builds the live URL with a one-time ticket, never the key", async () => {
    let seen = { url: "", method: "", key: "" };
    const api = new Api("se cret", "", (async (u: RequestInfo | URL, init?: RequestInit) => {
      seen = { url: String(u), method: init?.method ?? "", key: new Headers(init?.headers).get("X-API-Key") ?? "" };
      return new Response(JSON.stringify({ ticket: "0123abcd", expires_in_s: 30 }));
    }) as typeof fetch);
    const url = await api.liveUrl("av1", { protocol: "http:", host: "localhost:8000" });
    expect(url).toBe("ws://localhost:8000/v1/avatars/av1/live?ticket=0123abcd");
    expect(url).not.toContain("cret");
    expect(seen).toEqual({ url: "/v1/live/tickets", method: "POST", key: "se cret" });
  });
});
