"""deploy/k8s: every manifest validates offline against the Kubernetes schema, and the
deployments are wired the way the services expect (commands exist, probes, resources, HPAs)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import yaml

kubernetes_validate = pytest.importorskip("kubernetes_validate")

REPO = Path(__file__).resolve().parents[3]
K8S = REPO / "deploy" / "k8s"


def _docs():
    for path in sorted(K8S.glob("*.yaml")):
        if path.name == "kustomization.yaml":
            continue
        for doc in yaml.safe_load_all(path.read_text()):
            if doc:
                yield path.name, doc


def test_every_manifest_is_valid_kubernetes():
    docs = list(_docs())
    assert len(docs) >= 14
    for _, doc in docs:
        kubernetes_validate.validate(doc, "1.37.0", strict=True)


def test_kustomization_lists_every_manifest():
    listed = set(yaml.safe_load((K8S / "kustomization.yaml").read_text())["resources"])
    present = {p.name for p in K8S.glob("*.yaml")} - {"kustomization.yaml"}
    assert listed == present


def test_deployments_have_probes_resources_autoscalers_and_real_modules():
    docs = [d for _, d in _docs()]
    deployments = {d["metadata"]["name"]: d for d in docs if d["kind"] == "Deployment"}
    hpas = {d["spec"]["scaleTargetRef"]["name"] for d in docs if d["kind"] == "HorizontalPodAutoscaler"}
    assert set(deployments) == {"gateway", "worker", "tracking", "translation"}
    assert hpas == set(deployments)
    for name, dep in deployments.items():
        container = dep["spec"]["template"]["spec"]["containers"][0]
        assert container["resources"]["requests"]["cpu"]
        assert "livenessProbe" in container and "readinessProbe" in container
        module = container["command"][-1]
        assert importlib.util.find_spec(module) is not None, f"{name} runs {module}, which does not exist"
    gateway = deployments["gateway"]["spec"]["template"]["spec"]["containers"][0]
    assert gateway["readinessProbe"]["httpGet"]["path"] == "/readyz"
    assert gateway["livenessProbe"]["httpGet"]["path"] == "/healthz"


def test_ingress_supports_websockets_and_affinity():
    ingress = next(d for _, d in _docs() if d["kind"] == "Ingress")
    notes = ingress["metadata"]["annotations"]
    assert int(notes["nginx.ingress.kubernetes.io/proxy-read-timeout"]) >= 3600
    assert notes["nginx.ingress.kubernetes.io/affinity"] == "cookie"
