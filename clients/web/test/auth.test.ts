import { describe, expect, it } from "vitest";
import { fragmentWithoutKey, keyFromFragment, signInKey, STORAGE_KEY, type KeyStore } from "../src/auth";

function memory(initial: Record<string, string> = {}): KeyStore & { data: Record<string, string> } {
  const data = { ...initial };
  return {
    data,
    getItem: (k) => data[k] ?? null,
    setItem: (k, v) => { data[k] = v; },
    removeItem: (k) => { delete data[k]; },
  };
}

describe("sign-in from the printed link", () => {
  it("reads the key from the fragment and keeps it", () => {
    const store = memory();
    expect(signInKey("#key=dev-key-1", store)).toBe("dev-key-1");
    expect(store.data[STORAGE_KEY]).toBe("dev-key-1");
  });
  it("falls back to the kept key, and a link's key replaces it", () => {
    const store = memory({ [STORAGE_KEY]: "old" });
    expect(signInKey("", store)).toBe("old");
    expect(signInKey("#key=new", store)).toBe("new");
    expect(signInKey("", store)).toBe("new");
  });
  it("decodes escaped keys and ignores empty ones", () => {
    expect(keyFromFragment("#key=a%2Bb%20c")).toBe("a+b c");
    expect(keyFromFragment("#key=")).toBeNull();
    expect(keyFromFragment("#preview")).toBeNull();
  });
  it("removes only the key from the fragment", () => {
    expect(fragmentWithoutKey("#key=abc")).toBe("");
    expect(fragmentWithoutKey("#key=abc&view=live")).toBe("#view=live");
  });
});
