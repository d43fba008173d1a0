"""A tiny synthetic face model and a tiny trained + exported translation for the serving tests."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from magicmirror.translation.synthetic import synthetic_face_model


@pytest.fixture(scope="session")
def tiny_model():
    return synthetic_face_model(subdivisions=1, n_identity=6, n_expression=6, seed=1)


@pytest.fixture(scope="session")
def tiny_trained(tiny_model, tmp_path_factory):
    """(TrainedModels, data, weights folder) after one epoch of everything on a few shapes."""
    pytest.importorskip("torch")
    from magicmirror.translation.data import DataConfig, generate
    from magicmirror.translation.export import export_models
    from magicmirror.translation.training import TrainConfig, train_all

    data = generate(tiny_model, DataConfig(regular_identities=6, regular_expressions=5, caricature_base=30,
                                           caricature_expr_identities=6, caricature_expressions=5,
                                           test_identities=2, test_expressions=3))
    config = TrainConfig(vae_epochs_x=1, vae_epochs_y=1, gan_epochs=1, batch=10, ids_per_batch=2,
                         latent_x=16, latent_y=24, progress=False, threads=1)
    trained = train_all(tiny_model, data, config)
    out = tmp_path_factory.mktemp("weights")
    export_models(out, trained.vae_x, trained.vae_y, trained.id_y, trained.g, tiny_model.triangles,
                  {"face_model": tiny_model.name, "mu_smo": 1e-3}, data.caricature_expr)
    return trained, data, out


def _parse(blob: bytes):
    """(glTF JSON, accessor(i) -> (count, width) array) of a .glb's bytes."""
    jlen = struct.unpack_from("<I", blob, 12)[0]
    doc = json.loads(blob[20:20 + jlen])
    binary = blob[28 + jlen:]

    def acc(i):
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3}[a["type"]]
        dtype = np.uint32 if a["componentType"] == 5125 else np.float32
        return np.frombuffer(binary, dtype, a["count"] * width, view["byteOffset"]).reshape(a["count"], width)
    return doc, acc


@pytest.fixture(scope="session")
def parse_glb():
    return _parse
