"""One evaluation, two targets: Dr.Jit kernels and GLSL/HLSL source from the same code.

A lighting model writes its evaluation once, as ``trace(ops, x, y, z, p) -> (r, g, b)``
(E/π at the unit world normal (x, y, z)), with arithmetic operators and the functions of
``ops``; ``p`` are the model's stored floats (:meth:`~shref.models.base.LightingModel.
kernel_parameters`). Running it on

* :class:`DrJitOps` (``x, y, z`` Dr.Jit Float arrays, ``p`` opaque Dr.Jit scalars, so a
  new model of the same kind reuses the compiled kernel) gives the kernel of the normal
  pass (:func:`shref.reference.normal_pass.render_normal_functions`);
* :class:`ShaderOps` (symbolic values) records straight-line code, one statement per
  operation, that :func:`shader_function` prints as a GLSL or HLSL function with ``p``
  baked in as a constant array ``SHREF_P``.

The numpy reference of every model (``irradiance``) is written separately, so the tests
compare two implementations: the kernel and the printed shader against numpy.

The statements are plain enough to read back (``tests/models`` evaluates printed GLSL
with numpy): ``float tK = A op B;``, ``float tK = f(A[, B]);``, ``bool tK = A < B;`` and
``float tK = C ? A : B;`` with A, B, C names, literals or ``SHREF_P[i]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from ..registry import Registry

__all__ = ["DrJitOps", "ShaderOps", "Sym", "shader_function", "drjit_function",
           "SHADER_LANGUAGES", "literal"]

#: language -> (vector type, declaration prefix of constant arrays)
SHADER_LANGUAGES = Registry("shader language", {"glsl": ("vec3", "const"),
                                                "hlsl": ("float3", "static const")})


def literal(value: float) -> str:
    """A float literal both GLSL and HLSL read back to the same float64 value."""
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot write {value!r} into shader code")
    text = repr(value)
    if "e" not in text and "." not in text:
        text += ".0"
    return f"({text})" if text.startswith("-") else text


class Sym:
    """A scalar of generated code: a float literal or a named value on the tape."""

    __array_ufunc__ = None  # numpy scalars defer to the reflected operators below

    def __init__(self, tape: list, text: str | None = None, const: float | None = None,
                 kind: str = "float"):
        self.tape, self._text, self.const, self.kind = tape, text, const, kind

    def text(self) -> str:
        return literal(self.const) if self.const is not None else self._text

    def _lift(self, other) -> Sym:
        return other if isinstance(other, Sym) else Sym(self.tape, const=float(other))

    def _emit(self, expr: str, kind: str = "float") -> Sym:
        name = f"t{len(self.tape)}"
        self.tape.append((kind, name, expr))
        return Sym(self.tape, name, kind=kind)

    def _binary(self, other, op: str, fold: Callable[[float, float], float]) -> Sym:
        other = self._lift(other)
        if self.const is not None and other.const is not None:
            return Sym(self.tape, const=fold(self.const, other.const))
        return self._emit(f"{self.text()} {op} {other.text()}")

    def __add__(self, other):
        other = self._lift(other)
        if other.const == 0.0:
            return self
        if self.const == 0.0:
            return other
        return self._binary(other, "+", lambda a, b: a + b)

    __radd__ = __add__

    def __sub__(self, other):
        other = self._lift(other)
        if other.const == 0.0:
            return self
        return self._binary(other, "-", lambda a, b: a - b)

    def __rsub__(self, other):
        return self._lift(other).__sub__(self)

    def __mul__(self, other):
        other = self._lift(other)
        for a, b in ((self, other), (other, self)):
            if a.const == 1.0:
                return b
            if a.const == 0.0:
                return Sym(self.tape, const=0.0)
        return self._binary(other, "*", lambda a, b: a * b)

    __rmul__ = __mul__

    def __truediv__(self, other):
        other = self._lift(other)
        if other.const == 1.0:
            return self
        return self._binary(other, "/", lambda a, b: a / b)

    def __rtruediv__(self, other):
        return self._lift(other).__truediv__(self)

    def __neg__(self):
        return Sym(self.tape, const=0.0) - self

    def _compare(self, other, op: str) -> Sym:
        other = self._lift(other)
        return self._emit(f"{self.text()} {op} {other.text()}", kind="bool")

    def __lt__(self, other):
        return self._compare(other, "<")

    def __gt__(self, other):
        return self._compare(other, ">")

    def __le__(self, other):
        return self._compare(other, "<=")

    def __ge__(self, other):
        return self._compare(other, ">=")


class ShaderOps:
    """The functions of a trace, recorded as shader statements (module docstring)."""

    def __init__(self, parameter_count: int):
        self.tape: list = []
        self.x, self.y, self.z = (Sym(self.tape, name) for name in ("x", "y", "z"))
        self.p = [Sym(self.tape, f"SHREF_P[{i}]") for i in range(parameter_count)]

    def _call(self, name: str, *args) -> Sym:
        args = [a if isinstance(a, Sym) else Sym(self.tape, const=float(a)) for a in args]
        if all(a.const is not None for a in args):
            return Sym(self.tape, const=_FOLD[name](*(a.const for a in args)))
        return args[0]._emit(f"{name}({', '.join(a.text() for a in args)})")

    def sqrt(self, a):
        return self._call("sqrt", a)

    def exp(self, a):
        return self._call("exp", a)

    def abs(self, a):
        return self._call("abs", a)

    def pow(self, a, b):
        return self._call("pow", a, b)

    def maximum(self, a, b):
        return self._call("max", a, b)

    def minimum(self, a, b):
        return self._call("min", a, b)

    def select(self, condition: Sym, a, b) -> Sym:
        a = a if isinstance(a, Sym) else Sym(self.tape, const=float(a))
        b = b if isinstance(b, Sym) else Sym(self.tape, const=float(b))
        return condition._emit(f"{condition.text()} ? {a.text()} : {b.text()}")


_FOLD = {"sqrt": math.sqrt, "exp": math.exp, "abs": abs, "pow": math.pow, "max": max,
         "min": min}


class DrJitOps:
    """The functions of a trace on Dr.Jit arrays (the normal-pass kernel)."""

    def __init__(self, float_type, parameters: Sequence[float]):
        import drjit as dr

        self.dr = dr
        self.p = [dr.opaque(float_type, float(v)) for v in parameters]

    def sqrt(self, a):
        return self.dr.sqrt(a)

    def exp(self, a):
        return self.dr.exp(a)

    def abs(self, a):
        return self.dr.abs(a)

    def pow(self, a, b):
        return self.dr.power(a, b)

    def maximum(self, a, b):
        return self.dr.maximum(a, b)

    def minimum(self, a, b):
        return self.dr.minimum(a, b)

    def select(self, condition, a, b):
        return self.dr.select(condition, a, b)


def drjit_function(trace: Callable, parameters: Sequence[float]) -> Callable:
    """``f(x, y, z) -> (r, g, b)`` on Dr.Jit arrays; ``parameters`` become opaque scalars
    of the arrays' type on first use (one compiled kernel for every model of a kind)."""
    values = [float(v) for v in parameters]
    cache: dict = {}

    def f(x, y, z):
        kind = type(x)
        if kind not in cache:
            cache[kind] = DrJitOps(kind, values)
        ops = cache[kind]
        return tuple(trace(ops, x, y, z, ops.p))

    return f


def shader_function(trace: Callable, parameters: Sequence[float], *, language: str,
                    name: str, header: Sequence[str], scale: float = 1.0) -> str:
    """Source of ``vec3 NAME(vec3 n)`` (``float3`` in HLSL) returning ``scale`` × E/π.

    ``n`` must be a unit world normal (Mitsuba's world frame); ``parameters`` are written
    into ``SHREF_P`` at full float64 precision (read back exactly by the tests).
    """
    vec3, const = SHADER_LANGUAGES[language]
    ops = ShaderOps(len(parameters))
    rgb = trace(ops, ops.x, ops.y, ops.z, ops.p)
    rgb = [c if isinstance(c, Sym) else Sym(ops.tape, const=float(c)) for c in rgb]
    if scale != 1.0:
        rgb = [c * scale for c in rgb]
    count = max(1, len(parameters))
    values = ", ".join(literal(v) for v in parameters) or "0.0"
    lines = [f"// {h}" for h in header]
    if language == "glsl":
        lines.append(f"{const} float SHREF_P[{count}] = float[{count}]({values});")
    else:
        lines.append(f"{const} float SHREF_P[{count}] = {{{values}}};")
    lines.append(f"{vec3} {name}({vec3} n) {{")
    lines += ["    float x = n.x;", "    float y = n.y;", "    float z = n.z;"]
    lines += [f"    {kind} {tname} = {expr};" for kind, tname, expr in ops.tape]
    lines.append(f"    return {vec3}({', '.join(c.text() for c in rgb)});")
    lines.append("}")
    return "\n".join(lines) + "\n"
