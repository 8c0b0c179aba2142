#!/usr/bin/env python3
"""The deployment files agree with each other and with the code (no Docker, no cluster here).

- Every Kubernetes manifest under deploy/k8s validates against deploy/k8s/schemas (ajv, through
  tests/deploy/validate_k8s.mjs); manifests broken on purpose do not.
- The Dockerfile, docker/compose.yaml and the manifests name the set-up script, the health route,
  the non-root user, the store volume, and the same nginx hashing as the loopback test
  (tests/http/cluster_test.cpp runs docker/nginx/arealight.conf).

Run from the repository root: python3 tests/deploy/check_deploy.py
"""
import copy
import json
import os
import re
import subprocess
import sys
import unittest

import yaml

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
K8S = os.path.join(ROOT, "deploy", "k8s")
STORE = "/var/lib/arealight/store"
HEALTH = "/v1/health"


def read(*parts):
    with open(os.path.join(ROOT, *parts), encoding="utf-8") as f:
        return f.read()


def manifests():
    """{file name: [documents]} for every YAML under deploy/k8s."""
    out = {}
    for name in sorted(os.listdir(K8S)):
        if name.endswith(".yaml"):
            with open(os.path.join(K8S, name), encoding="utf-8") as f:
                out[name] = [d for d in yaml.safe_load_all(f) if d is not None]
    return out


def validate(named_docs):
    """[(name, doc)] -> {name: (valid, errors)} by ajv."""
    payload = json.dumps([{"name": n, "doc": d} for n, d in named_docs])
    run = subprocess.run(["node", os.path.join(ROOT, "tests", "deploy", "validate_k8s.mjs")],
                         input=payload, capture_output=True, text=True, cwd=ROOT, check=False)
    if run.returncode != 0:
        raise AssertionError("the ajv validator failed (npm ci run?): " + run.stderr[-2000:])
    out = {}
    for line in run.stdout.splitlines():
        r = json.loads(line)
        out[r["name"]] = (r["valid"], r["errors"])
    return out


def one(kind, docs=None):
    found = [d for ds in (docs or manifests()).values() for d in ds if d.get("kind") == kind]
    if len(found) != 1:
        raise AssertionError(f"expected one {kind} in deploy/k8s, found {len(found)}")
    return found[0]


def dockerfile_stages(text):
    """[(stage name, [instruction lines])], continuation lines joined, comments dropped."""
    lines, cur = [], ""
    for raw in text.splitlines():
        s = raw.strip()
        if not cur and (not s or s.startswith("#")):
            continue
        cur += (" " if cur else "") + s.rstrip("\\").strip()
        if not s.endswith("\\"):
            lines.append(cur)
            cur = ""
    stages = []
    for line in lines:
        m = re.match(r"FROM\s+\S+(?:\s+AS\s+(\S+))?", line, re.I)
        if m:
            stages.append((m.group(1) or "", []))
        elif stages:
            stages[-1][1].append(line)
    return stages


def quantity_mb(q):
    """A Kubernetes memory quantity ("16Gi", "512Mi", "2G", plain bytes) in MiB."""
    m = re.fullmatch(r"(\d+)(Ki|Mi|Gi|Ti|k|M|G|T)?", str(q))
    if not m:
        raise ValueError(f"not a memory quantity: {q!r}")
    scale = {None: 1, "Ki": 2**10, "Mi": 2**20, "Gi": 2**30, "Ti": 2**40,
             "k": 10**3, "M": 10**6, "G": 10**9, "T": 10**12}[m.group(2)]
    return int(m.group(1)) * scale / 2**20


def nginx_map(text):
    """The `map $uri $scene_key {...}` block, whitespace normalized."""
    m = re.search(r"map\s+\$uri\s+\$scene_key\s*\{[^}]*\}", text)
    return re.sub(r"\s+", " ", m.group(0)) if m else None


class Manifests(unittest.TestCase):
    def test_every_manifest_validates(self):
        docs = manifests()
        self.assertTrue({"deployment.yaml", "service.yaml", "pvc.yaml", "ingress.yaml",
                         "hpa.yaml"} <= set(docs), sorted(docs))
        named = [(f"{f}#{i}", d) for f, ds in docs.items() for i, d in enumerate(ds)]
        for name, (ok, errors) in validate(named).items():
            self.assertTrue(ok, f"{name}: {errors}")

    def test_broken_manifests_are_refused(self):
        docs = manifests()
        dep = copy.deepcopy(one("Deployment", docs))
        dep["spec"]["replicas"] = "two"
        bad_probe = copy.deepcopy(one("Deployment", docs))
        del bad_probe["spec"]["template"]["spec"]["containers"][0]["image"]
        typo = copy.deepcopy(one("Deployment", docs))
        typo["spec"]["template"]["spec"]["terminationGracePeriod"] = 60
        svc = copy.deepcopy(one("Service", docs))
        svc["spec"]["ports"][0]["port"] = 70000
        hpa = copy.deepcopy(one("HorizontalPodAutoscaler", docs))
        hpa["apiVersion"] = "autoscaling/v1"
        unknown = {"apiVersion": "v1", "kind": "Pod", "metadata": {"name": "x"}}
        results = validate([("replicas", dep), ("image", bad_probe), ("typo", typo),
                            ("port", svc), ("hpa", hpa), ("unknown", unknown)])
        for name, (ok, _) in results.items():
            self.assertFalse(ok, f"the broken manifest '{name}' passed the schema")

    def test_kustomization_lists_files_that_exist(self):
        k = one("Kustomization")
        for r in k["resources"]:
            self.assertTrue(os.path.exists(os.path.join(K8S, r)), r)


class Image(unittest.TestCase):
    def setUp(self):
        self.stages = dockerfile_stages(read("docker", "Dockerfile"))

    def test_build_stage_runs_the_setup_script(self):
        self.assertGreaterEqual(len(self.stages), 2, "a multi-stage Dockerfile")
        build = self.stages[0][1]
        self.assertTrue(any(re.match(r"RUN\s+scripts/setup\.sh(\s|$)", l) for l in build), build)
        runtime = self.stages[-1][1]
        self.assertTrue(any(re.search(r"setup\.sh\s+--runtime", l) for l in runtime), runtime)
        # The runtime list is one the set-up script has.
        self.assertIn('if [ "${1:-}" = "--runtime" ]', read("scripts", "setup.sh"))
        self.assertFalse(any(l.startswith("RUN scripts/setup.sh") for l in runtime),
                         "the runtime stage installs no build packages")

    def test_runtime_runs_as_a_user_that_is_not_root(self):
        runtime = self.stages[-1][1]
        users = [l.split()[1] for l in runtime if l.startswith("USER ")]
        self.assertEqual(len(users), 1, runtime)
        self.assertNotIn(users[0], ("root", "0"))
        useradd = next(l for l in runtime if "useradd" in l)
        self.assertIn(users[0], useradd)
        uid = int(re.search(r"--uid\s+(\d+)", useradd).group(1))
        pod = one("Deployment")["spec"]["template"]["spec"]["securityContext"]
        self.assertTrue(pod["runAsNonRoot"])
        self.assertEqual(pod["runAsUser"], uid, "the Deployment runs as the image's user")

    def test_health_check_store_volume_and_nvidia_egl(self):
        runtime = " \n".join(self.stages[-1][1])
        self.assertRegex(runtime, r"HEALTHCHECK .*curl .*" + re.escape(HEALTH))
        self.assertIn(f'VOLUME ["{STORE}"]', runtime)
        self.assertIn(f"AREALIGHT_STORE={STORE}", runtime)
        self.assertIn("NVIDIA_DRIVER_CAPABILITIES=graphics,compute,utility", runtime)
        m = re.search(r"COPY (docker/\S+\.json) /usr/share/glvnd/egl_vendor\.d/", runtime)
        self.assertIsNotNone(m, "the GLVND EGL vendor file for NVIDIA is installed")
        vendor = json.loads(read(m.group(1)))
        self.assertEqual(vendor["ICD"]["library_path"], "libEGL_nvidia.so.0")

    def test_dockerignore_keeps_local_builds_out(self):
        ignored = read(".dockerignore").split()
        for p in ("build", "node_modules", ".git"):
            self.assertIn(p, ignored)


class Cluster(unittest.TestCase):
    def setUp(self):
        with open(os.path.join(ROOT, "docker", "compose.yaml"), encoding="utf-8") as f:
            self.compose = yaml.safe_load(f)
        self.nginx = read("docker", "nginx", "arealight.conf")

    def test_compose_replicas_share_the_store_and_start_healthy(self):
        d = self.compose["services"]["arealightd"]
        self.assertIn(f"store:{STORE}", d["volumes"])
        self.assertIn("store", self.compose["volumes"])
        self.assertEqual(d["environment"]["AREALIGHT_STORE"], STORE)
        self.assertIn(f"http://127.0.0.1:8080{HEALTH}", d["healthcheck"]["test"])
        devices = d["deploy"]["resources"]["reservations"]["devices"]
        self.assertTrue(any(x["driver"] == "nvidia" and "gpu" in x["capabilities"] for x in devices))
        self.assertIn("replicas", d["deploy"])
        lb = self.compose["services"]["balancer"]
        self.assertEqual(lb["depends_on"]["arealightd"]["condition"], "service_healthy")
        # The balancer runs the very file the loopback test runs.
        self.assertIn("./nginx/arealight.conf:/etc/nginx/conf.d/default.conf:ro", lb["volumes"])
        self.assertIn('"/docker/nginx/arealight.conf"', read("tests", "http", "cluster_test.cpp"))

    def test_one_hashing_for_nginx_and_the_ingress(self):
        self.assertRegex(self.nginx, r"upstream arealight \{\s*hash \$scene_key consistent;")
        self.assertRegex(self.nginx, r"server arealightd:8080[^;]*;\s*# arealight-upstream")
        self.assertRegex(self.nginx, r"listen 8080;\s*# arealight-listen")
        ours = nginx_map(self.nginx)
        self.assertIsNotNone(ours)
        self.assertIn(r"~^/v1/scenes/(?<id>[^/]+) $id;", ours)
        config = one("ConfigMap", {"c": manifests()["ingress-nginx-config.yaml"]})
        self.assertEqual(nginx_map(config["data"]["http-snippet"]), ours,
                         "ingress-nginx maps the scene id as docker/nginx/arealight.conf does")
        ingress = one("Ingress")
        self.assertEqual(ingress["metadata"]["annotations"]
                         ["nginx.ingress.kubernetes.io/upstream-hash-by"], "$scene_key")

    def test_deployment_probes_health_mounts_the_store_and_drains(self):
        docs = manifests()
        dep = one("Deployment", docs)
        pod = dep["spec"]["template"]["spec"]
        c = pod["containers"][0]
        for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
            self.assertEqual(c[probe]["httpGet"]["path"], HEALTH, probe)
        self.assertEqual(c["resources"]["limits"]["nvidia.com/gpu"], 1)
        mounts = {m["name"]: m["mountPath"] for m in c["volumeMounts"]}
        self.assertEqual(mounts["store"], STORE)
        env = {e["name"]: e for e in c["env"]}
        self.assertEqual(env["AREALIGHT_STORE"]["value"], STORE)
        self.assertIn("secretKeyRef", env["AREALIGHT_TOKEN"]["valueFrom"])
        # The scenes' budget and two frame working sets (/v1/health's frame_reserved) fit the
        # container's memory limit, with a quarter of it left for the rest of the process.
        held_mb = int(env["AREALIGHT_MAX_SCENES_MB"]["value"]) + 2 * int(env["AREALIGHT_FRAME_MEMORY_MB"]["value"])
        self.assertLessEqual(held_mb, 0.75 * quantity_mb(c["resources"]["limits"]["memory"]))
        self.assertLessEqual(quantity_mb(c["resources"]["requests"]["memory"]),
                             quantity_mb(c["resources"]["limits"]["memory"]))
        claim = next(v for v in pod["volumes"] if v["name"] == "store")["persistentVolumeClaim"]
        pvc = one("PersistentVolumeClaim", docs)
        self.assertEqual(claim["claimName"], pvc["metadata"]["name"])
        self.assertIn("ReadWriteMany", pvc["spec"]["accessModes"], "every replica mounts it")
        # preStop, then SIGTERM's drain, both within the grace period.
        self.assertGreaterEqual(pod["terminationGracePeriodSeconds"], 30)
        svc = one("Service", docs)
        self.assertEqual(svc["spec"]["selector"], dep["spec"]["selector"]["matchLabels"])

    def test_autoscaler_reads_a_metric_the_daemon_exports(self):
        docs = manifests()
        hpa = one("HorizontalPodAutoscaler", docs)
        self.assertEqual(hpa["spec"]["scaleTargetRef"]["name"],
                         one("Deployment", docs)["metadata"]["name"])
        name = hpa["spec"]["metrics"][0]["pods"]["metric"]["name"]
        self.assertEqual(name, "arealight_queue_depth")
        self.assertIn(f"{name} ", read("server", "daemon", "metrics.cpp"))
        rules = one("ConfigMap", {"r": docs["prometheus-adapter-rules.yaml"]})
        self.assertIn(name, yaml.safe_load(rules["data"]["config.yaml"])["rules"][0]["seriesQuery"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
