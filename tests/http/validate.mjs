// Validates JSON instances against proto/schemas with ajv (JSON Schema 2020-12), for the HTTP
// tests. Reads {"schema": "schemas/scene.json", "instance": ...} (or an array of them) on stdin;
// prints {"valid": bool, "errors": ["path: message", ...]} per request, one line each.
import Ajv2020 from "ajv/dist/2020.js";
import { readFileSync, readdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const proto = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "proto");
const base = "https://arealight.invalid/";
// Strict about the schemas themselves (unknown keywords, bad formats); union types ("string or
// null") are allowed, and so is `required` inside a oneOf
// branch that names its properties elsewhere (how path_request.json picks its form).
const ajv = new Ajv2020({ allErrors: true, strict: true, strictRequired: false, allowUnionTypes: true });
for (const name of readdirSync(join(proto, "schemas")).filter((n) => n.endsWith(".json"))) {
  ajv.addSchema(JSON.parse(readFileSync(join(proto, "schemas", name), "utf8")), base + "schemas/" + name);
}

for (const name of readdirSync(join(proto, "schemas")).filter((n) => n.endsWith(".json"))) {
  ajv.getSchema(base + "schemas/" + name); // compiles each, so a broken schema fails every test
}

let input = "";
process.stdin.setEncoding("utf8");
for await (const chunk of process.stdin) input += chunk;
const parsed = JSON.parse(input);
for (const req of Array.isArray(parsed) ? parsed : [parsed]) {
  const validate = ajv.getSchema(base + req.schema);
  if (!validate) {
    console.log(JSON.stringify({ valid: false, errors: [`no schema ${req.schema}`] }));
    continue;
  }
  const valid = validate(req.instance);
  const errors = (validate.errors || []).map((e) =>
    `$${e.instancePath.replaceAll("/", ".")}: ${e.message}${e.params && Object.keys(e.params).length ? " " + JSON.stringify(e.params) : ""}`);
  console.log(JSON.stringify({ valid: Boolean(valid), errors }));
}
