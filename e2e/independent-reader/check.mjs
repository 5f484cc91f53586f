// An independent check of a recording (`node check.mjs run.mcap`): it is read with MCAP's own
// TypeScript reader (@mcap/core, chunks decompressed with fzstd), not with the Rust crate our
// recorder writes with, and every message whose schema is a Foxglove one (`foxglove.X`) is
// validated against the JSON Schema Foxglove publishes for X (@foxglove/schemas), with Ajv; every
// other message against the JSON Schema its channel carries in the file.
// It prints one JSON object: per channel its topic, schema, encoding, messages, and how many
// were validated (all of them) and found invalid (with the first few errors), and whether the file ended
// with a valid footer. It exits 1 when the file cannot be read or a message is invalid.
import { readFileSync } from "node:fs";
import { McapStreamReader } from "@mcap/core";
import * as published from "@foxglove/schemas/jsonschema.js";
import Ajv from "ajv";
import Ajv2020 from "ajv/dist/2020.js";
import { decompress } from "fzstd";

const file = process.argv[2];
const reader = new McapStreamReader({
  decompressHandlers: { zstd: (buffer) => decompress(buffer) },
});
reader.append(readFileSync(file));

const ajv = new Ajv({ strict: false, allErrors: true });
// schemars marks integers and floats with formats (uint64, double) Ajv does not know: annotations.
const ajv2020 = new Ajv2020({ strict: false, allErrors: true, validateFormats: false });
const validators = new Map();
const schemas = new Map();
const channels = new Map();
const decoder = new TextDecoder();
let failed = false;

for (let record; (record = reader.nextRecord()); ) {
  if (record.type === "Schema") {
    schemas.set(record.id, record);
  } else if (record.type === "Channel") {
    // The summary section repeats every channel: count each once.
    if (channels.has(record.id)) continue;
    const schema = schemas.get(record.schemaId);
    channels.set(record.id, {
      topic: record.topic,
      schema: schema ? schema.name : "",
      schemaEncoding: schema ? schema.encoding : "",
      messageEncoding: record.messageEncoding,
      messages: 0,
      validated: 0,
      invalid: 0,
      errors: [],
    });
  } else if (record.type === "Message") {
    const c = channels.get(record.channelId);
    c.messages += 1;
    if (!validators.has(c.schema)) {
      let validate;
      if (c.schema.startsWith("foxglove.")) {
        const schema = published[c.schema.slice("foxglove.".length)];
        if (!schema) throw new Error(`@foxglove/schemas has no ${c.schema}`);
        validate = ajv.compile(schema);
      } else {
        const own = [...schemas.values()].find((s) => s.name === c.schema);
        validate = ajv2020.compile(JSON.parse(decoder.decode(own.data)));
      }
      validators.set(c.schema, validate);
    }
    const validate = validators.get(c.schema);
    const ajvOf = c.schema.startsWith("foxglove.") ? ajv : ajv2020;
    const message = JSON.parse(decoder.decode(record.data));
    c.validated += 1;
    if (!validate(message)) {
      c.invalid += 1;
      failed = true;
      if (c.errors.length < 3) c.errors.push(ajvOf.errorsText(validate.errors));
    }
  }
}

const out = { file, complete: reader.done(), channels: [...channels.values()] };
console.log(JSON.stringify(out, null, 1));
process.exit(failed || !out.complete ? 1 : 0);
