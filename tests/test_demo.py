"""`make demo` runs end to end and prints each stage of the pipeline."""

from __future__ import annotations

from dynsim import demo


def test_demo_prints_every_stage(capsys):
    demo.main()
    out = capsys.readouterr().out
    for heading in ("Lagrange's equation, step by step", "State space", "Equilibria",
                    "Linear model", "Stability and modes", "Transfer function", "Simulation"):
        assert heading in out
    assert "theta = 0: stable" in out and "theta = pi: unstable" in out
    assert "c*theta' + g*l*m*sin(theta) + l**2*m*theta'' = tau" in out
