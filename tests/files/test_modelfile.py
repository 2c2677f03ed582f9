"""Model files (issue 12): every example file loads, saves, reloads and derives the same
equations; errors name the file, line and column; the settings drive the simulation."""

from __future__ import annotations

import keyword
import math
import pickle
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.files import modelfile
from dynsim.files.modelfile import ModelFileError, loads

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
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


# -- files that are not model files (reliability review F-7, MF32, PK05) ----------------
def test_an_endless_device_or_a_directory_is_refused_before_it_is_read(tmp_path):
    """F-7 (R_MF34_dev_zero.py): ds.load('/dev/zero') read forever; a non-regular file is
    now refused at once, and a regular file above the size limit without being parsed."""
    with pytest.raises(ModelFileError, match="/dev/zero: not a model file: it is not a "
                                             "regular file"):
        ds.load("/dev/zero")
    with pytest.raises(ModelFileError, match="not a regular file"):
        ds.load(tmp_path)
    big = tmp_path / "big.toml"
    with big.open("wb") as fh:
        fh.truncate(modelfile.MAX_BYTES + 1)
    with pytest.raises(ModelFileError, match=r"big.toml: not a model file: it is larger "
                                             r"than 8 MiB"):
        ds.load(big)


@pytest.mark.parametrize("data", [b'name = "caf\xe9"\nkind = "state_space"\n',
                                  pickle.dumps({"kind": "state_space"})],
                         ids=["latin-1", "pickle"])
def test_a_file_that_is_not_utf8_is_refused_with_its_name_and_nothing_runs(data, tmp_path):
    """MF32 / PK05: a latin-1 file or a pickle gave a bare UnicodeDecodeError; now the file's
    name, the offending byte and 'model files are UTF-8 TOML'."""
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    with pytest.raises(ModelFileError, match=r"bad.toml: not a model file: byte \d+ \(0x"
                                             r"[0-9a-f]{2}\) is not UTF-8; model files are "
                                             "UTF-8 TOML"):
        ds.load(path)


@pytest.mark.parametrize("name", sorted(keyword.kwlist))
def test_a_python_keyword_is_refused_as_a_name_where_it_is_declared(name):
    """MF28: a parameter named lambda was accepted, then its use failed as 'invalid syntax';
    every Python keyword is now refused in [parameters] (and as any other declared name)."""
    text = (f'kind = "state_space"\n[parameters]\n{name} = 2.0\n[state_space]\n'
            'states = ["x"]\nf = ["-x"]\n')
    with pytest.raises(ModelFileError, match=rf"m.toml:3:1: parameters.{name}: {name} is a "
                                             "Python keyword"):
        loads(text, "m.toml")
    with pytest.raises(ModelFileError, match="is a Python keyword"):
        loads(f'kind = "state_space"\ninputs = ["{name}"]\n[state_space]\nstates = ["x"]\n'
              'f = ["-x"]\n', "m.toml")


# -- usability review S5, S6 -------------------------------------------------------------
def test_x0_in_simulate_points_to_the_initial_table():
    """S5: x0 under [simulate] is refused with a pointer to [initial], on its own line."""
    text = ('kind = "state_space"\n[state_space]\nstates = ["x"]\nf = ["-x"]\n\n[simulate]\n'
            't_end = 1.0\nx0 = { x = 1.0 }\n')
    with pytest.raises(ModelFileError, match=r"s.toml:8:1: simulate.x0: the initial state is "
                                             r"a table of its own, \[initial\]"):
        loads(text, "s.toml")


TANKS = '''kind = "state_space"
inputs = ["q"]

[parameters]
a = 2.0

[units]
q = "m**3/s"

[state_space]
states = ["h"]
f = ["q - a*h"]

[initial]
h = 0.25

[simulate]
t_end = 3.0
inputs = { q = "SIGNAL" }
'''


def test_a_file_signal_may_be_a_sum_of_a_constant_and_signals():
    """S6: a trim value plus a step, as in Python; the run follows the closed form of
    h' = q - a h from h(0) = q0/a: h(3) = q0/a + (dq/a)(1 - exp(-a (3 - 1)))."""
    model = loads(TANKS.replace("SIGNAL", "0.5 + step(0.25, at=1.0) - 0.1*ramp(0.0)"))
    q = model.simulation["inputs"]["q"]
    assert q(0.5) == pytest.approx(0.5) and q(2.0) == pytest.approx(0.75)
    res = model.simulate(rtol=1e-12, atol=1e-12)
    assert res["h"][-1] == pytest.approx(0.25 + 0.125 * (1 - math.exp(-4.0)), rel=1e-9)


def test_an_unknown_signal_in_a_sum_is_refused_on_its_own_line_not_the_units_line():
    """S6: the error pointed to the [units] entry of the same name (line 8 here); it names
    the line of [simulate]'s inputs and the part that is not a signal."""
    with pytest.raises(ds.ModelError, match=r"s.toml:19:\d+: simulate.inputs.q: "
                                             r"'os.system\(1\)' is not one of the signals"):
        loads(TANKS.replace("SIGNAL", "0.5 + step(1.0) + os.system(1)"), "s.toml")
    for bad in ("step(1.0) / 0", "step(1.0) ** 2", "step(t)", "q"):
        with pytest.raises(ds.ModelError, match="s.toml:19"):
            loads(TANKS.replace("SIGNAL", bad), "s.toml")


@settings(max_examples=60, deadline=None)
@given(c=st.floats(-1e3, 1e3), a=st.floats(-10, 10), at=st.floats(0, 5),
       f=st.floats(0.1, 10), k=st.floats(-3, 3), tt=st.floats(0, 10))
def test_a_file_signal_equals_the_same_sum_built_in_python(c, a, at, f, k, tt):
    """The text of a sum of signals reads as the same Signal as the Python expression."""
    from dynsim import signals

    text = f"{c!r} + {a!r}*step(1.0, at={at!r}) - sine({k!r}, frequency={f!r})/2"
    got = modelfile.signal(text)
    ref = c + a * signals.step(1.0, at=at) - signals.sine(k, frequency=f) * 0.5
    assert got(tt) == pytest.approx(ref(tt), rel=1e-12, abs=1e-12)


# -- kind = "bodies" and "hamiltonian" ---------------------------------------------------
BODY = '''kind = "bodies"
coordinates = ["q"]

[parameters]
m = 1.0
l = 0.5
g = 9.81

[bodies]
gravity = "-g*N.z"
NONHOLONOMIC

[[bodies.frames]]
name = "B"
axis = "y"
angle = "q"

[[bodies.points]]
name = "P"
at = "AT"

[[bodies.parts]]
type = "Particle"
mass = "m"
point = "P"
'''


def body(at: str = "-l*B.z", nonholonomic: str = "") -> str:
    return BODY.replace("AT", at).replace("NONHOLONOMIC", nonholonomic)


def test_a_bodies_file_is_the_python_pendulum_built_from_frames():
    """A particle at -l B.z of a frame turned about N.y by q: the simple pendulum,
    m l^2 q'' + m g l sin q = 0, the same equations as ds.Frame/Point/Particle give."""
    model = loads(body())
    q = ds.coordinates("q")
    m, l, g = ds.parameters("m l g")
    N = ds.Frame("N")
    B = N.rotate_axis("y", q, name="B")
    P = ds.Point("O").locate(-l * B.z, name="P")
    ref = ds.Lagrangian.from_bodies([ds.Particle(m, P)], gravity=-g * N.z, coordinates=[q])
    assert same_model(model.state_space(), ref.equations().state_space())
    assert sp.simplify(model.equations().energy() - ref.equations().energy()) == 0


@pytest.mark.parametrize("at, match", [
    ("l*B.__class__", r"B.__class__ is not allowed; B has x, y, z"),
    ("l*m.real", r"Attribute is not allowed"),
    ("l*B.z.x", r"Attribute is not allowed"),
    ("l", r"'l' is not a vector"),
    ("B.z*B.z", r"cannot combine these terms"),
    ("B.z**2", r"only \+ - \* / are allowed between vectors"),
    ("-N", r"Frame cannot be negated"),
    ("sin(B.z)", r"sin:"),
    ("velocity(m)", r"velocity takes a point"),
    ("dot(B.z, 1)", r"dot takes vectors"),
    ("__import__(1)", r"__import__ is not a function a model may call"),
])
def test_a_bodies_vector_admits_unit_vectors_and_refuses_anything_else_by_line(at, match):
    """The parser stays a whitelist: only x, y, z of a frame; every refusal names the
    file, line and the expression."""
    with pytest.raises(ds.ModelError, match=r"b.toml:20:\d+: bodies.points\[0\]: .*" + match):
        loads(body(at), "b.toml")


@pytest.mark.slow
@settings(max_examples=80, deadline=None)
@given(attr=st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,12}", fullmatch=True))
def test_no_attribute_but_a_unit_vector_is_ever_read(attr):
    """Any other attribute name (dunders included) of a frame is refused, never looked up."""
    text = body(f"l*B.{attr} + l*B.x - l*B.z")  # (B.y alone would not move)
    if attr in ("x", "y", "z"):
        assert isinstance(loads(text).description, ds.Lagrangian)
    else:
        with pytest.raises(ds.ModelError, match=rf"B.{attr} is not allowed; B has x, y, z"):
            loads(text)


def test_a_nonholonomic_constraint_must_be_a_number_and_names_its_entry():
    with pytest.raises(ds.ModelError, match=r"bodies.nonholonomic: 'N.x' must be a number, "
                                            r"not a Vector"):
        loads(body(nonholonomic='nonholonomic = ["N.x"]'))
    with pytest.raises(ds.ModelError, match="'Q' is not a frame of the file"):
        loads(body().replace('axis = "y"', 'from = "Q"\naxis = "y"'))
    with pytest.raises(ds.ModelError, match="unknown field 'mas' of bodies.parts"):
        loads(body().replace('mass = "m"', 'mas = "m"'))


def test_a_hamiltonian_file_is_the_harmonic_oscillator():
    """H = p^2/(2 m) + k x^2/2 gives x' = p/m, p' = -k x."""
    model = loads('kind = "hamiltonian"\ncoordinates = ["x"]\n[parameters]\nm = 2.0\n'
                  'k = 8.0\n[hamiltonian]\nmomenta = ["p"]\nH = "p**2/(2*m) + k*x**2/2"\n')
    ss = model.state_space()
    assert ss.state_names == ["x", "p"]
    m, k = ds.parameters("m k")
    x, p = ss.states
    assert sp.simplify(sp.Matrix(ss.f) - sp.Matrix([p / m, -k * x])) == sp.zeros(2, 1)


def test_the_readme_model_files_load():
    """README's TOML blocks are files a user copies: each loads (the bodies one with the
    parameters it leaves out)."""
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", readme, flags=re.S)
    assert len(blocks) >= 2
    params = "[parameters]\nm = 1.0\ng = 9.81\nl = 0.1\nI1 = 1.0\nI3 = 1.5\n"
    for block in blocks:
        model = loads(block.replace("# [parameters] m, g, l, I1, I3 ...\n", params))
        assert model.kind in modelfile.KINDS
    assert loads(blocks[0]).initial == {"theta": 0.5}


def test_an_input_may_be_named_s_but_a_parameter_may_not():
    """s is the Laplace variable: a parameter s is refused, but an input s (an Input symbol,
    the converters' switching signal, as ds.inputs("s") in Python) is not mistaken for it."""
    ok = loads('kind = "state_space"\ninputs = ["s"]\n[state_space]\nstates = ["x"]\n'
               'f = ["-x + s"]\n')
    assert [u.name for u in ok.state_space().inputs] == ["s"]
    with pytest.raises(ModelFileError, match="t or s, which are taken"):
        loads('kind = "state_space"\n[parameters]\ns = 1.0\n[state_space]\nstates = ["x"]\n'
              'f = ["-s*x"]\n')


@pytest.mark.parametrize("table, match", [
    ('type = "LQG"', r"\[controller\] has type = \"PID\" or \"StateFeedback\""),
    ('type = "PID"\nkp = 1.0\nkq = 2.0', r"controller.kq: unknown entry 'kq' of a PID"),
    ('type = "PID"\nkd = 1.0', r"a derivative gain needs a filter time constant Tf"),
    ('type = "PID"\nkp = "zeta"', r"zeta is not declared"),
    ('type = "StateFeedback"\nK = [1.0, 2.0]', r"K is a list of rows, one per input"),
])
def test_a_controller_table_is_checked_where_it_is_read(table, match):
    text = ('kind = "state_space"\ninputs = ["u"]\n[state_space]\nstates = ["x"]\n'
            f'f = ["-x + u"]\n[controller]\n{table}\n')
    with pytest.raises(ds.ModelError, match=match):
        loads(text, "c.toml")


# -- friction and stops ---------------------------------------------------------------------
def test_friction_in_an_equation_is_ds_friction():
    """m x'' = F - k x - friction(x', Fc, Fs): the file's equation is the Python one, and a
    bad friction argument is refused with its line."""
    text = ('kind = "newton"\ncoordinates = ["x"]\ninputs = ["F"]\n[parameters]\nm = 1.0\n'
            'k = 2.0\nFc = 0.5\nFs = 0.8\n[newton]\nequations = ["m*x\'\' = F - k*x - '
            'friction(x\', Fc, Fs)"]\n')
    model = loads(text)
    x = ds.coordinates("x")
    m, k, Fc, Fs = ds.parameters("m k Fc Fs")
    F = ds.inputs("F")
    ref = ds.Newton([sp.Eq(m * x.diff(ds.t, 2), F - k * x - ds.friction(x.diff(ds.t), Fc,
                                                                         Fs=Fs))], [x])
    assert same_model(model.state_space(), ref.equations().state_space())
    with pytest.raises(ds.ModelError, match=r"f.toml:10:\d+: newton.equations\[0\]: "
                                            r"friction: .*Fc"):
        loads(text.replace("friction(x', Fc, Fs)", "friction(x', -1)"), "f.toml")


STOPPED = '''kind = "network"
inputs = ["F"]

[parameters]
m = 1.0
k = 4.0
Fc = 0.3

[[network.parts]]
type = "Mass"
args = ["m", "x"]

[[network.parts]]
type = "Spring"
args = ["k", "x"]

[[network.parts]]
type = "Friction"
args = ["Fc", "x"]
name = "fr"

[[network.parts]]
type = "Stop"
args = ["x"]
name = "stop"
options = { lower = -0.2, upper = 0.2, restitution = 0.5 }

[[network.parts]]
type = "Force"
args = ["F", "x"]

[initial]
x_dot = 2.0

[simulate]
t_end = 1.0
inputs = { F = 0.0 }
'''


@pytest.mark.slow
def test_a_netlist_with_friction_and_end_stops_is_the_python_netlist():
    """Friction and Stop parts in a file: the same model and the same run (impacts at
    the stops included) as ds.Friction and ds.Stop."""
    model = loads(STOPPED)
    m, k, Fc = ds.parameters("m k Fc")
    F = ds.inputs("F")
    net = ds.Network("network").add(
        ds.Mass(m, "x"), ds.Spring(k, "x"), ds.Friction(Fc, "x", name="fr"),
        ds.Stop("x", lower=-0.2, upper=0.2, restitution=0.5, name="stop"),
        ds.Force(F, "x"))
    ref = net.state_space()
    mine = model.state_space()
    assert mine.state_names == ref.state_names
    grid = np.linspace(0.0, 1.0, 101)  # (at an impact a run holds both sides)
    res = model.simulate(t_eval=grid)
    again = ref.simulate(1.0, x0={"x": 0.0, "x_dot": 2.0}, params=model.parameters,
                         inputs={F: 0.0}, t_eval=grid)
    assert res.status == again.status == "ok"
    assert np.abs(res["x"]).max() <= 0.2 + 1e-9  # the stops hold
    np.testing.assert_allclose(res.states, again.states, rtol=1e-10, atol=1e-12)


JUNK = ['"B.__dict__"', "[1, 2]", "{ a = 1 }", '"x*N.x"', "-1", '"q"', "true", "[[1], {}]"]


@settings(max_examples=120, deadline=None)
@given(data=st.data())
def test_a_mangled_example_file_loads_or_is_refused_as_a_model_error(data):
    """Every example file with one line deleted, or one value replaced by a value of another
    TOML type, either loads or raises ModelError: never a bare TypeError or KeyError from
    inside the reader (a list where a table belongs, a number where a list does)."""
    path = data.draw(st.sampled_from(FILES), label="file")
    lines = path.read_text().splitlines()
    k = data.draw(st.integers(0, len(lines) - 1), label="line")
    if "=" in lines[k] and data.draw(st.booleans(), label="replace"):
        key = lines[k].partition("=")[0]
        lines[k] = f"{key}= {data.draw(st.sampled_from(JUNK), label='value')}"
    else:
        del lines[k]
    try:
        loads("\n".join(lines) + "\n", path.name)
    except ds.ModelError:
        pass
