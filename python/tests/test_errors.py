"""Errors are Python exceptions of the FlexsweepError hierarchy with the CLI's text."""

import pytest

import flexsweep


def test_a_bad_key_names_the_line_and_key():
    spec = {"base": {"case": 1, "law": "ppc", "plant.l": -1.0}}
    with pytest.raises(flexsweep.SpecError) as e:
        flexsweep.run(spec, backend="cpu", progress=False)
    assert "<dict>:" in str(e.value) and "`base.plant.l`" in str(e.value)
    assert isinstance(e.value, flexsweep.FlexsweepError)


def test_a_bad_file_is_named_with_its_line(tmp_path, cli):
    p = tmp_path / "bad.toml"
    p.write_text('[sweep]\nname = "b"\n[base]\ncase = 1\n"law.k9" = 3.0\n')
    with pytest.raises(flexsweep.SpecError) as e:
        flexsweep.run(p, backend="cpu", progress=False)
    r = cli("run", p, "--out", tmp_path / "o", "--backend", "cpu", check=False)
    assert r.returncode != 0
    assert f"{p}:5" in str(e.value) and str(e.value) in r.stderr


def test_unknown_tier_and_backend_are_parameter_errors():
    with pytest.raises(flexsweep.ParameterError):
        flexsweep.simulate(tier="exact")
    with pytest.raises(flexsweep.FlexsweepError):
        flexsweep.simulate(precision="f16", backend="cpu")


def test_a_foreign_folder_is_refused_and_left_alone(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(flexsweep.RefusedError):
        flexsweep.run({"base": {"case": 1}}, out=out, backend="cpu", progress=False)
    assert (out / "notes.txt").read_text() == "mine"


def test_a_value_that_is_no_toml_is_refused():
    with pytest.raises(flexsweep.SpecError, match="no TOML value"):
        flexsweep.run({"base": {"case": object()}}, progress=False)
