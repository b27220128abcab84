"""The baselines in the compiled scenario runner: plant and baseline in one C call.

In: the baseline controllers of a scenario (``{label: controller}`` of
:mod:`smcgen.synthesis.baselines`), the model's :class:`~smcgen.ir.ControllerLaw` (how the
runner measures y and sends the setpoint, as for the model's controller), its
:class:`~smcgen.scenario.plant.PlantModel` (None for a transfer matrix) and a build folder.
Out: ``{label: runner}``, a :class:`~smcgen.sim.compiled_runner.CompiledRunner` (or
:class:`~smcgen.sim.compiled_runner.CompiledMatrixRunner`) whose ``run`` takes the
arguments of the model's own runner and returns the baseline's closed loop, equal to the
Python loop (:func:`~smcgen.sim.closed_loop.run_closed_loop` with the baseline) to
rounding; or None for a baseline without C (the caller keeps the Python loop), with the
reason in :attr:`BaselineRunners.notes`.

Each baseline is built once into ``folder/lib<NAME>_sim.so`` (NAME = model name, ``_bl_``
and a hash of its sources), and reused while its sources are the same.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from smcgen.errors import CodegenError

__all__ = ["BaselineRunners", "compile_baselines"]


@dataclass
class BaselineRunners:
    """``runners[label]``: a compiled runner, or None (then ``notes[label]`` says why);
    ``libraries[label]``: (path of the library, C name of the baseline) of a compiled one
    (its ``NAME_init``/``NAME_set_setpoint``/``NAME_step`` are exported too)."""

    runners: dict = field(default_factory=dict)
    notes: dict = field(default_factory=dict)
    libraries: dict = field(default_factory=dict)

    def get(self, label):
        return self.runners.get(label)


def _sources(ctrl, name, label, law, pm):
    from smcgen.codegen.baselines import baseline_sources
    from smcgen.codegen.plant import generate_matrix_runner, generate_runner
    files = baseline_sources(ctrl, name, label)
    if files is not None:
        files.update(generate_matrix_runner(law, name) if pm is None
                     else generate_runner(law, pm, name))
    return files


def _digest(files) -> str:
    h = hashlib.sha256()
    for fname in sorted(files):
        h.update(fname.encode() + b"\0" + files[fname] + b"\0")
    return h.hexdigest()


def compile_baselines(baselines: dict, law, pm, folder) -> BaselineRunners:
    """Build the runners of ``baselines`` (see module); ``pm`` None: a transfer matrix."""
    from smcgen.runtime.build import BuiltLibrary, build_runner
    from smcgen.sim.compiled_runner import CompiledMatrixRunner, CompiledRunner
    out = BaselineRunners()
    folder = Path(folder).resolve()
    ny = int(law.int_constants["NY"])
    reads_output = list(law.measured) == ["y"] or pm is None
    for label, ctrl in baselines.items():
        if not reads_output and not getattr(ctrl, "reads_states", False):
            # the runner feeds the controller's measured states; an output-feedback
            # baseline would read the first of them as the output
            out.runners[label] = None
            out.notes[label] = (f"{label} reads the output and the controller measures "
                                f"{', '.join(law.measured)}: Python loop on the output")
            continue
        try:
            # named by the hash of its sources (generated under a fixed name first), so a
            # changed baseline never reuses a library already loaded under the same path
            probe = _sources(ctrl, "baseline", label, law, pm)
            if probe is not None:
                name = f"{law.name}_bl_{_digest(probe)[:12]}"
                files = _sources(ctrl, name, label, law, pm)
            else:
                files = None
        except CodegenError as exc:
            out.runners[label], out.notes[label] = None, str(exc)
            continue
        if files is None:
            out.runners[label] = None
            out.notes[label] = f"no C for a {type(ctrl).__name__} baseline"
            continue
        folder.mkdir(parents=True, exist_ok=True)
        lib = build_runner(BuiltLibrary(name, folder / f"lib{name}.so", folder, {}, False),
                           files, _digest(files))
        out.libraries[label] = (lib, name)
        out.runners[label] = (CompiledMatrixRunner(lib, name, ny) if pm is None
                              else CompiledRunner(lib, name, ny))
    return out
