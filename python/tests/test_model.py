"""Model: default, TOML in and out, read-only attributes, variations, errors."""

import pickle
import tomllib

import numpy as np
import pytest

import rrs3
from conftest import run_cli


def test_default_is_the_command_lines_model(model):
    text = run_cli("model").stdout
    assert rrs3.Model.from_toml(text) == model
    assert model.to_toml() == rrs3.Model.from_toml(model.to_toml()).to_toml()


def test_attributes_are_the_toml_values(model):
    t = tomllib.loads(run_cli("model").stdout)
    assert model.gravity == t["gravity"]
    g = t["geometry"]
    assert (model.base_radius, model.platform_radius) == (g["base_radius"], g["platform_radius"])
    assert model.lower_link_length == g["lower_link_length"]
    assert model.upper_link_length == g["upper_link_length"]
    for name in ("lower_link", "upper_link"):
        for key in ("mass", "com_distance", "inertia"):
            assert getattr(model, f"{name}_{key}") == t[name][key]
    assert model.platform_mass == t["platform"]["mass"]
    assert model.platform_com_offset == t["platform"]["com_offset"]
    assert model.platform_inertia == tuple(t["platform"]["inertia"])
    assert model.payload_mass == t["payload"]["mass"]
    assert model.payload_com_offset == t["payload"]["com_offset"]
    assert model.payload_inertia == tuple(t["payload"]["inertia"])
    assert model.external_force == tuple(t["external_load"]["force"])


def test_attributes_are_read_only(model):
    with pytest.raises(AttributeError):
        model.base_radius = 0.5


def test_from_file_and_pathlike(model, tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(model.to_toml())
    assert rrs3.Model.from_toml(p) == model
    assert rrs3.Model.from_toml(str(p)) == model


def test_with_changes_only_what_is_named(model):
    m = model.with_(platform_radius=0.4, lower_link_mass=30.0)
    assert m.platform_radius == 0.4 and m.lower_link_mass == 30.0
    assert m.base_radius == model.base_radius
    assert model.platform_radius == 0.544  # the original is untouched
    bare = model.with_(payload=None, external_force=None)
    assert bare.payload_mass is None and bare.external_force is None
    back = bare.with_(payload_mass=50.0, payload_com_offset=0.25,
                      payload_inertia=[1.0, 0.7, 1.3], external_force=(100.0, 200.0, 150.0))
    assert back == model
    # The variation means what the TOML would mean.
    text = model.to_toml().replace("platform_radius = 0.544", "platform_radius = 0.4")
    assert rrs3.Model.from_toml(text) == model.with_(platform_radius=0.4, base_radius=0.544)


def test_pickle_round_trip(model):
    m = model.with_(gravity=9.80665)
    assert pickle.loads(pickle.dumps(m)) == m


def test_errors(model, tmp_path):
    for cls in (rrs3.ModelError, rrs3.UnreachableError, rrs3.SingularityError):
        assert issubclass(cls, ValueError)
    with pytest.raises(rrs3.ModelError, match="lower_link_length"):
        model.with_(lower_link_length=-1.0)
    with pytest.raises(rrs3.ModelError, match="line 3: invalid type"):
        rrs3.Model.from_toml("gravity = 9.81\n[geometry]\nbase_radius = 'x'\n")
    with pytest.raises(rrs3.ModelError, match="cannot read"):
        rrs3.Model.from_toml(tmp_path / "missing.toml")
    with pytest.raises(rrs3.ModelError, match="unknown field"):
        rrs3.Model.from_toml(model.to_toml() + "\ncolour = 'red'\n")
    with pytest.raises(TypeError, match="unknown parameter 'radius'"):
        model.with_(radius=1.0)
    with pytest.raises(TypeError, match="must be a number"):
        model.with_(gravity="high")
    with pytest.raises(ValueError, match="no payload"):
        model.with_(payload=None).with_(payload_mass=3.0)
    with pytest.raises(ValueError, match="expected shape"):
        model.with_(platform_inertia=[1.0, 2.0])
    with pytest.raises(TypeError):
        rrs3.Model.from_toml(3.5)
    err = pytest.raises(rrs3.ModelError, model.with_, upper_link_inertia=0.0).value
    assert err.leg is None and err.shortfall is None and err.measure is None
