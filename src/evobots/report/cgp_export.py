"""A CGP champion as standalone code for a robot: C for a microcontroller, or Python.

The modern counterpart of seed 000's generated Scout program. The code imports nothing of
evobots and computes exactly what the in-simulator controller does (the tests compile the
C, run both on inputs recorded from a simulation and compare to 1e-9):

- C: ``void evobots_controller(double t, const double in[], double out[])`` for
  feed-forward and cyclic graphs; a recurrent graph keeps its node values in a
  ``struct evobots_state`` that ``evobots_reset`` clears and the controller takes first.
- Python: ``controller(t, inputs) -> outputs`` (and a ``Controller`` class with ``reset``
  for recurrent graphs).

``t`` is the time in seconds since the start of the episode (the wave nodes' clock);
``in`` holds the sensor values in the order the comment lists (ignored, every input 0.5,
when the graph was evolved without sensors); ``out`` gets one value in [-1, 1] per output,
clipped or scaled by tanh as the controller's ``output_scaling`` says.
Only active nodes are written; parameters are baked in as exact decimal constants.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..controllers.cgp import DEFAULT_INPUT, CGPProgram
from ..controllers.cgp_functions import EXP_CAP, FUNCTIONS, TINY, WAVE_SECONDS
from ..controllers.cgp_graph import ActiveGraph, Node
from ..controllers.cgp_kernel import BIG

if TYPE_CHECKING:
    import numpy as np

    from ..controllers.cgp import CGPEncoding

FORMATS = ("c", "python")


def _num(x: float) -> str:
    return repr(float(x))


def _expr(node: Node, lang: str, ref: Callable[[int], str]) -> str:
    """The node's function applied to its sources, as the kernel computes it (a
    one-source function's unused second argument is its first)."""
    f = FUNCTIONS[node.function]
    srcs = [ref(s) for s in node.sources]
    fields = {"a": srcs[0] if srcs else "0.0", "t": "t"}
    fields["b"] = srcs[1] if len(srcs) > 1 else fields["a"]
    if node.params:
        lo, hi = WAVE_SECONDS
        if node.function.startswith("wave"):
            fields["p0"] = _num(lo + (hi - lo) * node.params[0])
            fields["p1"] = _num(lo + (hi - lo) * node.params[1])
        else:
            fields["p0"] = _num(node.params[0])
    return (f.py if lang == "python" else f.c).format(**fields)


C_HELPERS = {
    "clampv": "static double clampv(double x) { return x > EVOBOTS_BIG ? EVOBOTS_BIG : "
              "(x < -EVOBOTS_BIG ? -EVOBOTS_BIG : x); }",
    "clip1": "static double clip1(double x) { return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x); }",
    "tanh1": "static double tanh1(double x) { return tanh(x); }",
    "pdiv": f"static double pdiv(double a, double b) {{ return fabs(b) > {TINY!r} ? a / b "
            ": 0.0; }",
    "plog": f"static double plog(double a) {{ return fabs(a) > {TINY!r} ? log(fabs(a)) "
            ": 0.0; }",
    "plog10": f"static double plog10(double a) {{ return fabs(a) > {TINY!r} ? "
              "log10(fabs(a)) : 0.0; }",
    "pexp": f"static double pexp(double a) {{ return exp(a < {EXP_CAP!r} ? a : "
            f"{EXP_CAP!r}); }}",
    "cmp": "static double cmp(double a, double b) { return (double)((a - b > 0.0) - "
           "(a - b < 0.0)); }",
    "wave": """static double wave(double t, double attack, double decay, double shift) {
    double period = attack + decay;
    double tau = fmod(t + shift * period, period);
    if (tau < 0.0) tau += period;
    return tau < attack ? -cos(M_PI * tau / attack) : cos(M_PI * (tau - attack) / decay);
}""",
}

PY_HELPERS = {
    "clampv": """def clampv(x):
    return BIG if x > BIG else (-BIG if x < -BIG else x)""",
    "clip1": """def clip1(x):
    return 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)""",
    "tanh1": """def tanh1(x):
    return math.tanh(x)""",
    "pdiv": f"""def pdiv(a, b):
    return a / b if abs(b) > {TINY!r} else 0.0""",
    "plog": f"""def plog(a):
    return math.log(abs(a)) if abs(a) > {TINY!r} else 0.0""",
    "plog10": f"""def plog10(a):
    return math.log10(abs(a)) if abs(a) > {TINY!r} else 0.0""",
    "pexp": f"""def pexp(a):
    return math.exp(min(a, {EXP_CAP!r}))""",
    "cmp": """def cmp(a, b):
    return 1.0 if a > b else (-1.0 if a < b else 0.0)""",
    "wave": """def wave(t, attack, decay, shift):
    period = attack + decay
    tau = (t + shift * period) % period
    if tau < attack:
        return -math.cos(math.pi * tau / attack)
    return math.cos(math.pi * (tau - attack) / decay)""",
}


def _helpers(table: dict[str, str], code: list[str], sep: str) -> str:
    """The helper functions the code calls (C's -Wall refuses unused static ones)."""
    text = "\n".join(code)
    return sep.join(body for name, body in table.items()
                    if re.search(rf"\b{name}\(", text)) + "\n"


def _lines(graph: ActiveGraph, lang: str, scaling: str = "clip"
           ) -> tuple[list[str], list[str]]:
    """(node assignments of one pass, output expressions, clipped or tanh-scaled)."""
    ni = len(graph.inputs)
    inputs = "in_" if lang == "python" else "x"

    def ref(s: int) -> str:
        return f"{inputs}[{s}]" if s < ni else f"v[{s - ni}]"

    body = [f"v[{node.index}] = clampv({_expr(node, lang, ref)})" for node in graph.nodes]
    wrap = "tanh1" if scaling == "tanh" else "clip1"
    return body, [f"{wrap}({ref(s)})" for s in graph.output_sources]


def to_c(encoding: CGPEncoding, genome: np.ndarray, note: str = "") -> str:
    """One genome's controller as C (see the module's docstring)."""
    return c_code(encoding.program(genome, note))


def to_python(encoding: CGPEncoding, genome: np.ndarray, note: str = "") -> str:
    """One genome's controller as Python (see the module's docstring)."""
    return python_code(encoding.program(genome, note))


def code(program: CGPProgram, fmt: str) -> str:
    """``program`` in ``fmt``, one of :data:`FORMATS`."""
    if fmt == "c":
        return c_code(program)
    if fmt == "python":
        return python_code(program)
    raise NotImplementedError(fmt)


def _parts(program: CGPProgram, lang: str) -> tuple[list[str], list[str], int, int]:
    """What the C and the Python share: the node lines and output expressions in ``lang``,
    the inputs, and the passes per call (a cyclic graph's two)."""
    graph = program.graph
    body, outs = _lines(graph, lang, program.scaling)
    return body, outs, len(graph.inputs), 2 if graph.mode == "cyclic" else 1


def c_code(program: CGPProgram) -> str:
    graph, reads, note, nn = program.graph, program.reads, program.note, program.n_nodes
    body, outs, ni, passes = _parts(program, "c")
    recurrent = graph.mode == "recurrent"
    head = [
        "/* evobots CGP controller: generated code, it needs only <math.h> (link with -lm).",
        f" * {note}" if note else " *",
        f" * mode {graph.mode}, {len(graph.nodes)} active of {nn} nodes, "
        f"{passes} pass(es) per call.",
        " * inputs:  " + (", ".join(f"in[{i}] {n}" for i, n in enumerate(graph.inputs))
                          if reads else f"none read: every input is {DEFAULT_INPUT}"),
        " * outputs: " + ", ".join(f"out[{i}] {n}" for i, n in enumerate(graph.outputs)),
        " * t: seconds since the start of the episode. */",
        "#include <math.h>",
        "#ifndef M_PI",
        "#define M_PI 3.14159265358979323846",
        "#endif",
        "",
        f"#define EVOBOTS_INPUTS {ni}",
        f"#define EVOBOTS_OUTPUTS {len(graph.outputs)}",
        f"#define EVOBOTS_NODES {nn}",
        f"#define EVOBOTS_BIG {BIG!r}  /* node values are kept within +-this */",
        "",
    ]
    code: list[str] = []
    if recurrent:
        code += [
            "/* A recurrent graph remembers every node's value from the previous call. */",
            "struct evobots_state { double v[EVOBOTS_NODES]; };",
            "",
            "void evobots_reset(struct evobots_state *s) {",
            "    for (int i = 0; i < EVOBOTS_NODES; i++) s->v[i] = 0.0;",
            "}",
            "",
            "void evobots_controller(struct evobots_state *s, double t, const double in[], "
            "double out[]) {",
            "    double *v = s->v;",
        ]
    else:
        code += [
            "void evobots_controller(double t, const double in[], double out[]) {",
            "    double v[EVOBOTS_NODES] = {0.0};",
        ]
    if reads:
        code.append("    const double *x = in;")
    else:
        code += ["    double x[EVOBOTS_INPUTS];",
                 f"    for (int i = 0; i < EVOBOTS_INPUTS; i++) x[i] = {DEFAULT_INPUT!r};",
                 "    (void)in;"]
    code += ["    (void)t;", "    (void)x;"]
    for p in range(passes):
        if passes > 1:
            code.append(f"    /* pass {p + 1} */")
        code += [f"    {line};" for line in body]
    code += [f"    out[{i}] = {o};" for i, o in enumerate(outs)]
    code += ["}", ""]
    return "\n".join([*head, _helpers(C_HELPERS, code, "\n"), *code])


def python_code(program: CGPProgram) -> str:
    graph, reads, note, nn = program.graph, program.reads, program.note, program.n_nodes
    body, outs, ni, passes = _parts(program, "python")
    ins = (", ".join(f"{i}: {n}" for i, n in enumerate(graph.inputs)) if reads
           else f"none read: every input is {DEFAULT_INPUT}")
    step = [f"        {line}" for line in body]
    helpers = _helpers(PY_HELPERS, step + outs, "\n\n\n")
    code = [
        '"""evobots CGP controller (generated code; it imports only the standard library).',
        "",
        note,
        f"Mode {graph.mode}, {len(graph.nodes)} active of {nn} nodes.",
        f"Inputs ({ni}): {ins}.",
        "Outputs: " + ", ".join(f"{i}: {n}" for i, n in enumerate(graph.outputs)) + ".",
        "t: seconds since the start of the episode.",
        '"""',
        "",
        *(["import math", ""] if "math." in helpers + "\n".join(step) else []),
        f"INPUTS = {ni}",
        f"OUTPUTS = {len(graph.outputs)}",
        f"BIG = {BIG!r}  # node values are kept within +-BIG",
        "",
        "",
    ]
    fill = ("        in_ = [float(x) for x in inputs]" if reads else
            f"        in_ = [{DEFAULT_INPUT!r}] * INPUTS")
    code += [
        helpers,
        "",
        "class Controller:",
        '    """Call it every control step; ``reset()`` before a new episode."""',
        "",
        "    def __init__(self):",
        "        self.reset()",
        "",
        "    def reset(self):",
        f"        self.v = [0.0] * {nn}",
        "",
        "    def __call__(self, t, inputs=()):",
        fill,
        "        v = self.v" if graph.mode == "recurrent" else f"        v = [0.0] * {nn}",
    ]
    for _ in range(passes):
        code += step
    code += [f"        return [{', '.join(outs)}]", "", "",
             "_default = Controller()", "", "",
             "def controller(t, inputs=()):",
             '    """The outputs at time ``t`` for sensor ``inputs`` (one shared state)."""',
             "    return _default(t, inputs)", ""]
    return "\n".join(code)
