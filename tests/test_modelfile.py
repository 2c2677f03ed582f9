"""Model files (issue 12): every example file loads, saves, reloads and derives the same
equations; errors name the file, line and column; the settings drive the simulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import dynsim as ds
from dynsim.modelfile import ModelFileError, loads

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
FILES = sorted(EXAMPLES.glob("*.toml"))


def same_model(a, b) -> bool:
    E1, phi1 = a.implicit
    E2, phi2 = b.implicit
    return (a.state_names == b.state_names
            and sp.simplify(E1 - E2) == sp.zeros(*E1.shape)
            and sp.simplify(phi1 - phi2) == sp.zeros(*phi1.shape))


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_every_example_file_round_trips_to_the_same_equations(path, tmp_path):
    model = ds.load(path)
    out = tmp_path / path.name
    model.save(out)
    again = ds.load(out)
    assert again.document == model.document
    assert same_model(model.state_space(), again.state_space())
    res = model.simulate()
    assert res.status == "ok" and len(res.t) > 1


def test_the_pendulum_file_is_the_hand_written_pendulum():
    model = ds.load(EXAMPLES / "pendulum.toml")
    th = ds.coordinates("theta")
    m, l, g, b = ds.parameters("m l g b")
    tau = ds.inputs("tau")
    ref = ds.Lagrangian(m * l**2 * th.diff(ds.t) ** 2 / 2, -m * g * l * sp.cos(th),
                        b * th.diff(ds.t) ** 2 / 2, forces={th: tau}).equations().state_space()
    assert same_model(model.state_space(), ref)
    assert model.units["g"] == "m/s**2" and model.notes["m"] == "bob mass"
    res = model.simulate(t_end=2.0)
    assert res["theta"][0] == pytest.approx(0.5)
    assert len(res.t) == 501  # t_eval_points


def test_errors_name_the_file_line_and_column():
    text = 'kind = "lagrangian"\ncoordinates = ["q"]\n\n[lagrangian]\nT = "q\'**2/2 + m"\n'
    with pytest.raises(ds.ModelError, match=r"model.toml:5:\d+: lagrangian.T: m is not "
                                            "declared"):
        loads(text, "model.toml")
    with pytest.raises(ModelFileError, match="model.toml: not valid TOML"):
        loads("kind = \n", "model.toml")
    with pytest.raises(ModelFileError, match="kind must be one of"):
        loads('kind = "magic"\n', "model.toml")
    bad_part = ('kind = "network"\n[[network.parts]]\ntype = "Rocket"\nargs = []\n')
    with pytest.raises(ModelFileError, match="part type 'Rocket' is not known"):
        loads(bad_part, "net.toml")
    with pytest.raises(ds.ModelError, match="not one of the signals"):
        loads('kind = "state_space"\ninputs = ["u"]\n[state_space]\nstates = ["x"]\n'
              'f = ["-x + u"]\n[simulate]\ninputs = { u = "os.system(1)" }\n', "s.toml")


def test_a_model_file_pickles_and_simulates_the_same():
    import pickle

    model = ds.load(EXAMPLES / "mass_spring.toml")
    again = pickle.loads(pickle.dumps(model))
    np.testing.assert_array_equal(model.simulate().states, again.simulate().states)
