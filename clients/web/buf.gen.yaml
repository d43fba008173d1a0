# TypeScript for proto/ (protoc-gen-es): `npm run gen`; test/generated.test.ts checks it is current.
version: v2
inputs:
  - directory: ../../proto
plugins:
  - local: node_modules/.bin/protoc-gen-es
    out: src/gen
    opt: target=ts
