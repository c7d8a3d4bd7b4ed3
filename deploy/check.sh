#!/usr/bin/env bash
# Checks of the deployment files, run by .ci/run:
# 1. the Dockerfile's dependency stage works: its stub step (deploy/stub-targets.sh) runs on a copy of the manifest
#    and `cargo check --locked` must accept the stubbed tree (cargo refuses a manifest whose targets are missing,
#    which the old stub hid behind `|| true`); the Dockerfile must run that script and must not swallow failures;
# 2. the Kubernetes manifests pass `kubernetes-validate --strict` (installed into a venv under target/) and keep
#    the security context: seccompProfile RuntimeDefault, non-root, no privilege escalation, all capabilities
#    dropped, a read-only root with an emptyDir on /tmp, and a startup probe on every container that serves HTTP.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

echo "== Dockerfile dependency stage"
if grep -n '|| true' Dockerfile; then
  echo "Dockerfile: a build step swallows its failure (|| true)" >&2
  exit 1
fi
grep -q 'sh deploy/stub-targets.sh && cargo build --release --locked --bin boresim' Dockerfile \
  || { echo "Dockerfile: the dependency stage does not run deploy/stub-targets.sh" >&2; exit 1; }
copy=$(mktemp -d)
trap 'rm -rf "$copy"' EXIT
cp Cargo.toml Cargo.lock "$copy/"
cp -r .cargo "$copy/"
mkdir -p "$copy/deploy"
cp deploy/stub-targets.sh "$copy/deploy/"
# the same target directory as the test run: the dependencies are checked already, only the stub crate compiles
(cd "$copy" && sh deploy/stub-targets.sh && CARGO_TARGET_DIR="$root/target" cargo check --locked --offline --quiet --bin boresim)
echo "stub step: ok"

echo "== Compose file"
# no password in the file: PostgreSQL and boresim read theirs from secret files
# (comment lines are skipped: the file's header shows how to make the secret files)
if grep -vE '^[[:space:]]*#' deploy/docker-compose.yml | grep -nE 'POSTGRES_PASSWORD:|BORESIM_DATABASE_URL:|://[^/@ ]+:[^/@ ]+@'; then
  echo "deploy/docker-compose.yml: a password in plain text (use the secret files)" >&2
  exit 1
fi
grep -q 'POSTGRES_PASSWORD_FILE' deploy/docker-compose.yml && grep -q 'BORESIM_DATABASE_URL_FILE' deploy/docker-compose.yml \
  || { echo "deploy/docker-compose.yml: the secret files are not wired" >&2; exit 1; }
echo "compose: ok"

echo "== Kubernetes manifests"
venv=target/deploy-venv
if [ ! -x "$venv/bin/kubernetes-validate" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install -q kubernetes-validate
fi
"$venv/bin/kubernetes-validate" --strict deploy/k8s/*.yaml
"$venv/bin/python" - deploy/k8s/*.yaml <<'PY'
import sys, yaml
bad = []
for path in sys.argv[1:]:
    for doc in yaml.safe_load_all(open(path)):
        if not doc or doc.get("kind") != "Deployment":
            continue
        name = f"{path}:{doc['metadata']['name']}"
        pod = doc["spec"]["template"]["spec"]
        psc = pod.get("securityContext", {})
        if psc.get("seccompProfile", {}).get("type") != "RuntimeDefault":
            bad.append(f"{name}: pod seccompProfile is not RuntimeDefault")
        if not psc.get("runAsNonRoot"):
            bad.append(f"{name}: pod may run as root")
        empty_dirs = {v["name"] for v in pod.get("volumes", []) if "emptyDir" in v}
        for c in pod["containers"]:
            csc = c.get("securityContext", {})
            cname = f"{name}/{c['name']}"
            if csc.get("allowPrivilegeEscalation") is not False:
                bad.append(f"{cname}: privilege escalation allowed")
            if csc.get("capabilities", {}).get("drop") != ["ALL"]:
                bad.append(f"{cname}: capabilities not all dropped")
            if not csc.get("readOnlyRootFilesystem"):
                bad.append(f"{cname}: root filesystem writable")
            tmp = [m for m in c.get("volumeMounts", []) if m["mountPath"] == "/tmp" and m["name"] in empty_dirs]
            if not tmp:
                bad.append(f"{cname}: no emptyDir on /tmp under the read-only root")
            if c.get("ports") and "startupProbe" not in c:
                bad.append(f"{cname}: serves HTTP without a startup probe")
if bad:
    print("\n".join(bad), file=sys.stderr)
    sys.exit(1)
print("security context: ok")
PY
