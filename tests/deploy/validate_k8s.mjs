// Validates Kubernetes manifests against the JSON Schemas in deploy/k8s/schemas with ajv (JSON
// Schema 2020-12), for tests/deploy/check_deploy.py. Reads [{"name": ..., "doc": {...}}, ...] on
// stdin (YAML already parsed); prints one {"name", "valid", "errors"} line per document.
import Ajv2020 from "ajv/dist/2020.js";
import { readFileSync, readdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const dir = join(dirname(fileURLToPath(import.meta.url)), "..", "..", "deploy", "k8s", "schemas");
const base = "https://arealight.invalid/k8s/";
const ajv = new Ajv2020({ allErrors: true, strict: true, allowUnionTypes: true });
for (const name of readdirSync(dir).filter((n) => n.endsWith(".json"))) {
  ajv.addSchema(JSON.parse(readFileSync(join(dir, name), "utf8")));
}

let input = "";
process.stdin.setEncoding("utf8");
for await (const chunk of process.stdin) input += chunk;
for (const { name, doc } of JSON.parse(input)) {
  const kind = doc && typeof doc.kind === "string" ? doc.kind : "";
  const validate = ajv.getSchema(base + kind + ".json");
  if (!validate) {
    console.log(JSON.stringify({ name, valid: false, errors: [`no schema for kind '${kind}'`] }));
    continue;
  }
  const valid = validate(doc);
  const errors = (validate.errors || []).map((e) =>
    `${e.instancePath || "/"}: ${e.message}${e.params && Object.keys(e.params).length ? " " + JSON.stringify(e.params) : ""}`);
  console.log(JSON.stringify({ name, valid: Boolean(valid), errors }));
}
