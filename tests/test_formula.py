"""Tests of coopgvf.model.formula: safe parsing of formula text, evaluation and exact
derivatives."""

from __future__ import annotations

import ast
import importlib
import inspect
import math
import pickle
import warnings

import numpy as np
import pytest
import sympy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from coopgvf.errors import FormulaError
from coopgvf.model import formula as formula_module
from coopgvf.model.formula import (
    ALLOWED_CONSTANTS,
    ALLOWED_FUNCTIONS,
    Formula,
    constant,
    parse,
)
from coopgvf.model.formula.syntax import _bracket_depth

RNG = np.random.default_rng(20240611)
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- values ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("pi/4", math.pi / 4),
        ("2**-1", 0.5),
        ("e", math.e),
        ("abs(-3)", 3.0),
        ("-2**2", -4.0),
        ("(-2)**2", 4.0),
        ("2**3**2", 512.0),
        ("1 + 2*3 - 4/8", 6.5),
        ("-(1 - 3)", 2.0),
        ("+5", 5.0),
        ("1e-3", 1e-3),
        ("10**300", 1e300),
        ("10**-300", 1e-300),
        ("sqrt(2)**2", 2.0),
        ("atan2(1, -1)", 0.75 * math.pi),
        ("min(3, -1, 2)", -1.0),
        ("max(3, -1, 2)", 3.0),
        ("floor(-2.5) + ceil(2.1)", 0.0),
        ("sign(-0.5)", -1.0),
        ("log(e**2)", 2.0),
        ("exp(690)", math.exp(690)),
        ("  pi  ", math.pi),
        ("(1 +\n 2)", 3.0),
    ],
)
def test_constant_values(text, expected):
    assert constant(text) == pytest.approx(expected, rel=1e-14, abs=0)
    assert Formula(text).value() == pytest.approx(expected, rel=1e-14, abs=0)


def test_exact_numbers():
    assert parse("1/3") == sympy.Rational(1, 3)
    assert isinstance(parse("7"), sympy.Integer)
    assert isinstance(parse("0.5"), sympy.Float)
    assert parse("2**-1") == sympy.Rational(1, 2)
    assert parse("e") == sympy.E
    assert parse("pi") == sympy.pi
    assert parse("0x10") == 16


def test_constant_numbers_pass_through():
    assert constant(3) == 3.0
    assert isinstance(constant(3), float)
    assert constant(0.25) == 0.25
    assert constant(np.float64(1.5)) == 1.5
    assert constant(np.int64(7)) == 7.0
    for bad in (math.inf, -math.inf, math.nan, True, None, [1.0], "inf", "nan", 10**400):
        with pytest.raises(FormulaError):
            constant(bad)


@pytest.mark.parametrize("text", ["sqrt(-1)", "log(-1)", "asin(2)", "(-8)**(1/3)"])
def test_complex_constants_refused(text):
    with pytest.raises(FormulaError, match="not a real number") as info:
        constant(text)
    assert repr(text)[1:-1] in str(info.value)
    with pytest.raises(FormulaError, match="not a real number"):
        Formula(text).value()


def test_complex_intermediate_with_real_result():
    assert constant("sqrt(-1)**2") == -1.0
    assert constant("abs(sqrt(-4))") == 2.0


@pytest.mark.parametrize("text", ["1e308*10", "1e200*1e150", "10**300*10**90"])
def test_non_finite_constants_refused(text):
    with pytest.raises(FormulaError, match="finite"):
        constant(text)


def test_two_cos_theta_on_arrays():
    f = Formula("2*cos(theta)", ["theta"])
    for theta in (
        np.linspace(-10.0, 10.0, 101),
        RNG.uniform(-100.0, 100.0, size=(4, 7)),
        np.array([0.0, np.pi / 3, np.pi]),
    ):
        out = f(theta)
        assert isinstance(out, np.ndarray)
        assert out.shape == theta.shape
        np.testing.assert_allclose(out, 2.0 * np.cos(theta), rtol=1e-14, atol=1e-14)
    assert f(np.pi) == pytest.approx(-2.0)


def test_half_sin_t():
    f = Formula("0.5*sin(t)", ["t"])
    t = np.linspace(0.0, 20.0, 57)
    np.testing.assert_allclose(f(t), 0.5 * np.sin(t), rtol=1e-14, atol=1e-15)
    assert f(1.0) == pytest.approx(0.5 * math.sin(1.0), rel=1e-15)


def test_atan2_argument_order():
    f = Formula("atan2(y, x)", ["x", "y"])
    x = RNG.uniform(-3.0, 3.0, 50)
    y = RNG.uniform(-3.0, 3.0, 50)
    np.testing.assert_allclose(f(x, y), np.arctan2(y, x), rtol=1e-14)
    assert f(-1.0, 1.0) == pytest.approx(0.75 * math.pi)
    assert f(1.0, 0.0) == pytest.approx(0.0)


def test_minus_x_squared_precedence():
    f = Formula("-x**2", ["x"])
    x = np.array([-2.0, -1.0, 0.0, 3.0])
    np.testing.assert_array_equal(f(x), -(x**2))


NUMPY_EQUIVALENTS = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "asin": np.arcsin,
    "acos": np.arccos,
    "atan": np.arctan,
    "sinh": np.sinh,
    "cosh": np.cosh,
    "tanh": np.tanh,
    "exp": np.exp,
    "log": lambda u: np.log(u + 2.0),
    "sqrt": lambda u: np.sqrt(u + 2.0),
    "abs": np.abs,
    "sign": np.sign,
    "floor": np.floor,
    "ceil": np.ceil,
}


@pytest.mark.parametrize("name", sorted(NUMPY_EQUIVALENTS))
def test_each_function_matches_numpy(name):
    arg = "u + 2" if name in ("log", "sqrt") else "u"
    f = Formula(f"{name}({arg})", ["u"])
    u = np.linspace(-0.99, 0.99, 41)
    np.testing.assert_allclose(f(u), NUMPY_EQUIVALENTS[name](u), rtol=1e-13, atol=1e-15)


def test_min_max_broadcast():
    f = Formula("max(x, y, 0)", ["x", "y"])
    g = Formula("min(x, y)", ["x", "y"])
    x = np.array([-1.0, 2.0, 0.5])
    y = np.array([[0.25], [-3.0]])
    np.testing.assert_array_equal(f(x, y), np.maximum(np.maximum(x, y), 0.0))
    np.testing.assert_array_equal(g(x, y), np.minimum(x, y))


def test_allowed_names():
    assert set(ALLOWED_FUNCTIONS) == {
        "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
        "exp", "log", "sqrt", "abs", "sign", "floor", "ceil", "min", "max",
    }  # fmt: skip
    assert set(ALLOWED_CONSTANTS) == {"pi", "e"}
    assert ALLOWED_CONSTANTS["e"] == sympy.E
    with pytest.raises(TypeError):
        ALLOWED_FUNCTIONS["eval"] = eval  # type: ignore[index]


# --- the Formula object -----------------------------------------------------------------------


def test_formula_attributes():
    f = Formula("x*y + 1", ["x", "y"])
    assert f.text == "x*y + 1"
    assert f.variables == ("x", "y")
    assert all(isinstance(s, sympy.Symbol) and s.is_real for s in f.symbols)
    assert [s.name for s in f.symbols] == ["x", "y"]
    x, y = f.symbols
    assert f.expr == x * y + 1
    assert not f.is_constant
    assert str(f) == "x*y + 1"
    assert repr(f) == "Formula('x*y + 1', variables=('x', 'y'))"
    assert Formula("pi", ["t"]).is_constant
    assert Formula("pi", ["t"]).value() == math.pi


def test_formula_from_number():
    f = Formula(0.1)
    assert f.text == repr(0.1)
    assert f.value() == 0.1
    assert f.is_constant
    assert Formula(3, ["t"])(np.zeros(2)).tolist() == [3.0, 3.0]
    assert Formula(3).text == "3.0"
    with pytest.raises(FormulaError, match="bool"):
        Formula(True)
    with pytest.raises(FormulaError, match="list"):
        Formula([1, 2])  # type: ignore[arg-type]


def test_value_of_non_constant_names_variables():
    with pytest.raises(FormulaError, match="depends on y") as info:
        Formula("2*y", ["x", "y"]).value()
    assert "'2*y'" in str(info.value)
    with pytest.raises(FormulaError, match="depends on x, y"):
        Formula("y*x", ["x", "y"]).value()


def test_constant_refuses_variables():
    with pytest.raises(FormulaError, match="unknown symbol 't'"):
        constant("t + 1")


def test_from_expr_maps_symbols_by_name():
    t_plain = sympy.Symbol("t")
    f = Formula.from_expr(t_plain**2 + 1, ["t"])
    assert f.expr.free_symbols == {sympy.Symbol("t", real=True)}
    assert f(np.array([0.0, 2.0])).tolist() == [1.0, 5.0]
    assert Formula.from_expr(sympy.Integer(2), ["t"])(np.ones(3)).tolist() == [2.0] * 3
    with pytest.raises(FormulaError, match="not among the variables"):
        Formula.from_expr(sympy.Symbol("q") + t_plain, ["t"])
    with pytest.raises(FormulaError, match="sympy expression"):
        Formula.from_expr("t + 1", ["t"])  # type: ignore[arg-type]


def test_equality_and_hash():
    a = Formula("sin(t) + 1", ["t"])
    b = Formula("1 + sin(t)", ["t"])
    assert a == b
    assert hash(a) == hash(b)
    assert a != Formula("sin(t) + 1", ["t", "s"])
    assert a != Formula("sin(t) + 2", ["t"])
    assert a != "sin(t) + 1"


@pytest.mark.parametrize(
    "variables", [["pi"], ["sin"], ["x", "x"], ["1x"], ["a b"], ["lambda"], [3], ["e"]]
)
def test_bad_variable_names(variables):
    with pytest.raises(FormulaError):
        parse("1", variables)
    with pytest.raises(FormulaError):
        Formula("1", variables)


def test_single_string_is_one_variable():
    assert Formula("theta", "theta").variables == ("theta",)


def test_wrong_number_of_arguments():
    f = Formula("x + y", ["x", "y"])
    with pytest.raises(TypeError, match="2 argument"):
        f(1.0)


# --- vectorisation --------------------------------------------------------------------------


def test_constant_formula_returns_full_shape():
    f = Formula("1", ["t"])
    t = np.linspace(0.0, 1.0, 5)
    out = f(t)
    assert isinstance(out, np.ndarray)
    assert out.shape == (5,)
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, np.ones(5))
    out[0] = 7.0  # the result is a fresh, writable array
    np.testing.assert_array_equal(f(t), np.ones(5))
    assert f(2.0) == 1.0
    assert isinstance(f(2.0), float)
    assert Formula("pi")() == math.pi


def test_broadcasting_two_variables():
    f = Formula("x + 10*y", ["x", "y"])
    x = np.arange(4.0)
    y = np.arange(3.0).reshape(3, 1)
    out = f(x, y)
    assert out.shape == (3, 4)
    np.testing.assert_array_equal(out, x + 10 * y)
    # a formula using only one of its variables still has the broadcast shape
    g = Formula("x", ["x", "y"])
    assert g(x, y).shape == (3, 4)
    assert g(2.0, y).shape == (3, 1)
    np.testing.assert_array_equal(g(2.0, y), np.full((3, 1), 2.0))


def test_scalar_inputs_give_float():
    f = Formula("x**2", ["x"])
    assert isinstance(f(3.0), float)
    assert f(3.0) == 9.0
    assert isinstance(f(np.float64(3.0)), float)
    assert isinstance(f(np.array(3.0)), float)
    assert f(3) == 9.0  # integers are evaluated as floats
    assert Formula("x**-1", ["x"])(np.array([2, 4])).tolist() == [0.5, 0.25]
    assert f([1.0, 2.0]).tolist() == [1.0, 4.0]


def test_big_exact_numbers_evaluate_as_floats():
    f = Formula("10**300*10**99*x + 10**20 - y/10**300/10**99", ["x", "y"])
    assert Formula("x/10**300/10**99 + 10**20", ["x"])(1.0) == 1e20
    assert f(np.array([1.0, -1.0]), 1.0).tolist() == [math.inf, -math.inf]


def test_complex_numeric_result_refused():
    f = Formula("sqrt(-1)*x", ["x"])
    with pytest.raises(FormulaError, match="complex"):
        f(np.ones(3))
    with pytest.raises(FormulaError, match="cannot evaluate formula 'atan2"):
        Formula("atan2(t, log(-1))", ["t"])(1.0)


# --- derivatives ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "variable", "order", "closed_form"),
    [
        ("0.5*sin(t)", "t", 1, lambda t: 0.5 * np.cos(t)),
        ("0.5*sin(t)", "t", 2, lambda t: -0.5 * np.sin(t)),
        ("2*cos(theta)", "theta", 1, lambda t: -2.0 * np.sin(t)),
        ("2*cos(theta)", "theta", 3, lambda t: 2.0 * np.sin(t)),
        ("exp(-t**2)", "t", 1, lambda t: -2.0 * t * np.exp(-(t**2))),
        ("t**3", "t", 3, lambda t: np.full_like(t, 6.0)),
        ("t**3", "t", 4, lambda t: np.zeros_like(t)),
        ("sqrt(1 + t**2)", "t", 1, lambda t: t / np.sqrt(1.0 + t**2)),
        ("log(2 + cos(t))", "t", 1, lambda t: -np.sin(t) / (2.0 + np.cos(t))),
        ("atan(t)", "t", 1, lambda t: 1.0 / (1.0 + t**2)),
        ("tanh(t)", "t", 1, lambda t: 1.0 - np.tanh(t) ** 2),
        ("abs(t)", "t", 1, np.sign),
        ("pi", "t", 1, lambda t: np.zeros_like(t)),
    ],
)
def test_derivative_closed_forms(text, variable, order, closed_form):
    d = Formula(text, [variable]).derivative(variable, order)
    assert isinstance(d, Formula)
    assert d.variables == (variable,)
    t = np.linspace(-3.0, 3.0, 61) + 0.013  # avoid t = 0 exactly for abs
    out = d(t)
    assert out.shape == t.shape
    np.testing.assert_allclose(out, closed_form(t), rtol=1e-12, atol=1e-12)


def test_derivative_is_exact_sympy_expression():
    f = Formula("x**2*y + sin(x)", ["x", "y"])
    x, y = f.symbols
    assert f.derivative("x").expr == 2 * x * y + sympy.cos(x)
    assert f.derivative("y").expr == x**2
    assert f.derivative("x", 2).expr == 2 * y - sympy.sin(x)
    assert f.derivative("x", 0) == f


def test_derivative_of_piecewise_constant_functions_is_zero():
    f = Formula("floor(2*t) + ceil(sin(t)) + sign(t**2) + max(t, 1)", ["t"])
    d = f.derivative("t")
    t = np.array([-0.7, 0.3, 2.2])
    np.testing.assert_array_equal(d(t), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(f.derivative("t", 2)(t), np.zeros(3))


def test_derivative_of_max_broadcasts():
    # sympy prints these Heaviside steps as a Piecewise that does not broadcast
    f = Formula("-max(max(1e-300, t), -x) + min(x, t)", ["x", "t"])
    x = np.array([-1.0, 0.3, 2.0])
    np.testing.assert_array_equal(f.derivative("x")(x, 0.6), [2.0, 1.0, 0.0])
    np.testing.assert_array_equal(f.derivative("t")(x, 0.6), [0.0, -1.0, 0.0])
    g = Formula("max(x, t)", ["x", "t"]).derivative("x")
    np.testing.assert_array_equal(g(np.array([0.0, 0.5, 1.0]), 0.5), [0.0, 0.5, 1.0])
    assert pickle.loads(pickle.dumps(g))(1.0, 0.5) == 1.0


def test_derivative_errors():
    f = Formula("t**2", ["t"])
    with pytest.raises(FormulaError, match="'s'"):
        f.derivative("s")
    for order in (-1, 1.5, True):
        with pytest.raises(FormulaError, match="order"):
            f.derivative("t", order)  # type: ignore[arg-type]


FD_CASES = [
    ("0.5*sin(t)", ["t"]),
    ("2*cos(theta)", ["theta"]),
    ("exp(-t**2/4)*cos(3*t) + t**3/7", ["t"]),
    ("atan2(y, x)", ["x", "y"]),
    ("sqrt(x**2 + y**2 + 1) * tanh(x - y)", ["x", "y"]),
    ("log(3 + sin(x*y)) + cosh(x/3)", ["x", "y"]),
]


@pytest.mark.parametrize(("text", "variables"), FD_CASES)
def test_derivatives_match_central_differences(text, variables):
    f = Formula(text, variables)
    points = [RNG.uniform(0.5, 2.0, size=20) * RNG.choice([-1.0, 1.0], size=20)]
    points += [RNG.uniform(0.5, 2.0, size=20) for _ in variables[1:]]
    h1, h2 = 1e-6, 1e-4
    for i, name in enumerate(variables):
        step = np.zeros(len(variables))
        step[i] = 1.0

        def at(shift, step=step):
            return f(*(p + shift * s for p, s in zip(points, step, strict=True)))

        first = f.derivative(name)(*points)
        np.testing.assert_allclose(first, (at(h1) - at(-h1)) / (2 * h1), rtol=1e-6, atol=1e-7)
        second = f.derivative(name, 2)(*points)
        fd2 = (at(h2) - 2.0 * f(*points) + at(-h2)) / h2**2
        np.testing.assert_allclose(second, fd2, rtol=1e-4, atol=1e-4)


# --- pickling -------------------------------------------------------------------------------


def test_pickle_round_trip():
    f = Formula("0.5*sin(t) + max(t, 1)", ["t"])
    t = np.linspace(-2.0, 5.0, 13)
    before = f(t)  # compiles the numpy evaluator, which is not picklable itself
    g = pickle.loads(pickle.dumps(f))
    assert g == f
    assert g.text == f.text and g.variables == f.variables and g.symbols == f.symbols
    np.testing.assert_array_equal(g(t), before)
    d = pickle.loads(pickle.dumps(f.derivative("t")))
    np.testing.assert_allclose(d(t), f.derivative("t")(t))
    c = pickle.loads(pickle.dumps(Formula("pi/4")))
    assert c.value() == math.pi / 4


# --- refused inputs -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("foo(t)", r"unknown function 'foo'.*allowed functions: abs, acos"),
        ("open('x')", r"unknown function 'open'"),
        ("eval('1')", r"unknown function 'eval'"),
        ("foo + 1", r"unknown symbol 'foo' in formula 'foo \+ 1'; allowed: t, pi, e"),
        ("sin", r"function 'sin' used without arguments"),
        ("1 +* 2", r"syntax error in formula '1 \+\* 2' at column 4: invalid syntax"),
        ("t +", r"syntax error.*column 4"),
        ("   t t", r"syntax error.*column 6"),
        ("sin(", r"syntax error.*never closed"),
        ("__import__('os').system('echo hacked')", "attribute access is not allowed"),
        ("().__class__", "attribute access is not allowed"),
        ("().__class__.__bases__[0].__subclasses__()", "attribute access is not allowed"),
        ("t.real", "attribute access is not allowed"),
        ("lambda: 1", "lambda expressions are not allowed"),
        ("[1,2]", "lists are not allowed"),
        ("(1, 2)", "tuples are not allowed"),
        ("{1}", "sets are not allowed"),
        ("{1: 2}", "dictionaries are not allowed"),
        ("'abc'", "strings are not allowed"),
        ("b'abc'", "strings are not allowed"),
        ("f'{t}'", "f-strings are not allowed"),
        ("t if t else 1", "conditional expressions"),
        ("1 < 2", "comparisons are not allowed"),
        ("t and 1", "boolean operators"),
        ("not t", "operator not is not allowed"),
        ("~t", "operator ~ is not allowed"),
        ("t[0]", "subscripts"),
        ("[t for t in (1, 2)]", "comprehensions are not allowed"),
        ("sum(t for t in (1, 2))", "unknown function 'sum'"),
        ("(y := 2)", r"assignment expressions \(:=\) are not allowed"),
        ("sin(*t)", "starred arguments"),
        ("sin(1)(2)", "only calls of named functions"),
        ("True", "constant True is not allowed"),
        ("None", "constant None is not allowed"),
        ("...", "not allowed"),
        ("1j", "complex numbers are not allowed"),
        ("t^2", r"operator \^ is not allowed; use \*\* for powers"),
        ("t // 2", "operator // is not allowed"),
        ("t % 2", "operator % is not allowed"),
        ("t @ t", "operator @ is not allowed"),
        ("t << 1", "operator << is not allowed"),
        ("sin(x=1)", "keyword arguments are not allowed"),
        ("max(t, **{})", "keyword arguments are not allowed"),
        ("sin(1, 2)", "function 'sin' takes 1 argument, got 2"),
        ("atan2(1)", "function 'atan2' takes 2 arguments, got 1"),
        ("max(t)", "function 'max' takes at least 2 arguments, got 1"),
        ("9**9**9", "exponent too large"),
        ("10**10**10", "exponent too large"),
        ("2**100000", "exponent too large"),
        ("t**100000", "exponent too large"),
        ("2**-100000", "exponent too large"),
        ("2**(10**300)", "exponent too large"),
        ("2**exp(100)", "exponent too large"),
        ("(99**99)**99", "constant too large"),
        ("((99**99)**99)**99", "constant too large"),
        ("2**1000", "constant too large"),
        ("0.5**1000", "constant too large"),
        ("1e300**2", "constant too large"),
        ("exp(1000)", "constant too large"),
        ("sinh(exp(10))", "constant too large"),
        ("exp(exp(exp(exp(5))))", "constant too large"),
        ("10**300*10**300", "constant too large"),
        ("floor(10**300*10**200)", "constant too large"),
        ("exp(600)*exp(600)*exp(600)", "constant too large"),
        ("floor(exp(600)*exp(600))", "constant too large"),
        ("1" * 101, "integer literal with more than 100 digits"),
        ("0x" + "f" * 90, "integer literal with more than 100 digits"),
        ("1e999", "out of range"),
        ("1/0", "division by zero"),
        ("0**-1", "undefined"),
        ("log(0)", "undefined"),
        ("atan2(0, 0)", "undefined"),
        ("tan(pi/2)", "undefined"),
        ("t/(1 - 1)", "division by zero"),
        ("min(1, sqrt(-1))", "cannot build formula"),
        ("1 +\n 2", "(?s)syntax error.*column 4"),
        ("(1 +\n 2 +* 3)", "(?s)syntax error.*at line 2, column 5: invalid syntax"),
        ("(1 +\n 2 3)", "(?s)syntax error.*column 2: invalid syntax. Perhaps you forgot a comma"),
        ("\x00", "null bytes"),
        ("\ud800", "cannot read formula"),
    ],
)
def test_refused_with_message(text, message):
    with pytest.raises(FormulaError, match=message) as info:
        parse(text, ["t"])
    # every message quotes the formula, on one line: characters that do not show as
    # themselves (a newline, a NUL, a lone surrogate) written as Python escapes
    shown = "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in text)
    assert f"'{shown}'" in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text",
    [
        "(" * 200 + "1" + ")" * 200,
        "(" * 51 + "1" + ")" * 51,
        "[" * 60 + "1" + "]" * 60,
        "-" * 60 + "1",
        "sin(" * 60 + "1" + ")" * 60,
        "2**" * 60 + "1",
    ],
)
def test_deep_nesting_refused(text):
    with pytest.raises(FormulaError, match="nesting too deep"):
        parse(text)


def test_moderate_nesting_and_long_chains_accepted():
    assert constant("(" * 50 + "1" + ")" * 50) == 1.0
    assert constant("-" * 40 + "1") == 1.0
    assert constant("+".join(["1"] * 400)) == 400.0  # left-associative chains do not nest
    f = Formula("*".join(["(1 + t/100)"] * 80), ["t"])
    assert f(1.0) == pytest.approx(1.01**80)


def test_too_long_text_refused():
    text = "+".join(["1"] * 501)
    assert len(text) > 1000
    with pytest.raises(FormulaError, match="too long") as info:
        parse(text)
    assert "'1+1+1+" in str(info.value)
    assert constant("+".join(["1"] * 500)) == 500.0  # 999 characters


@pytest.mark.parametrize("text", ["", "   ", "\n\t"])
def test_empty_text_refused(text):
    with pytest.raises(FormulaError, match="empty formula"):
        parse(text)


@pytest.mark.parametrize("value", [None, 1.5, b"1", ["1"], {"a": 1}, Formula("1")])
def test_parse_wrong_type(value):
    with pytest.raises(FormulaError, match=type(value).__name__):
        parse(value)  # type: ignore[arg-type]


def test_hostile_code_is_never_executed(tmp_path):
    target = tmp_path / "hacked"
    hostile = [
        f"__import__('os').system('touch {target}')",
        f"open('{target}', 'w').write('x')",
        f"__import__('pathlib').Path('{target}').touch()",
        f"exec(\"open('{target}', 'w')\")",
        f"eval(\"open('{target}', 'w')\")",
        f"[c for c in ().__class__.__base__.__subclasses__()] or open('{target}', 'w')",
        f"(lambda: open('{target}', 'w'))()",
        f"t if open('{target}', 'w') else t",
    ]
    for text in hostile:
        with pytest.raises(FormulaError):
            parse(text, ["t"])
        with pytest.raises(FormulaError):
            Formula(text, ["t"])
        with pytest.raises(FormulaError):
            constant(text)
    assert not target.exists()


def test_no_eval_on_the_text(monkeypatch):
    """Parsing and evaluating works with eval and sympy's string parser disabled."""
    import builtins

    import sympy.parsing.sympy_parser as sympy_parser

    def forbidden(*args, **kwargs):
        raise AssertionError("eval-like function called")

    monkeypatch.setattr(builtins, "eval", forbidden)
    monkeypatch.setattr(sympy_parser, "parse_expr", forbidden)
    monkeypatch.setattr(sympy, "sympify", forbidden)
    monkeypatch.setattr(sympy, "parse_expr", forbidden)
    assert constant("pi/4") == pytest.approx(math.pi / 4)
    f = Formula("0.5*sin(t) + atan2(t, 2) + max(t, 0)", ["t"])
    assert f.derivative("t").expr.has(sympy.cos)
    with pytest.raises(FormulaError):
        parse("sympify('1')")


def test_source_never_calls_eval():
    """No module of the formula package evaluates text (the package is several modules)."""
    import pkgutil

    names = [formula_module.__name__] + [
        f"{formula_module.__name__}.{m.name}" for m in pkgutil.iter_modules(formula_module.__path__)
    ]
    assert len(names) > 5 and f"{formula_module.__name__}.syntax" in names
    for name in names:
        tree = ast.parse(inspect.getsource(importlib.import_module(name)))
        called = {
            node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            for node in ast.walk(tree)
            if isinstance(node, ast.Call)
        }
        assert not called & {"eval", "exec", "compile", "sympify", "parse_expr", "S"}, name


# --- fuzzing --------------------------------------------------------------------------------

VARIABLES = ("x", "t")


def _parse_or_refuse(text: str) -> sympy.Expr | None:
    try:
        result = parse(text, VARIABLES)
    except FormulaError:
        return None
    assert isinstance(result, sympy.Expr)
    return result


@FUZZ
@given(st.text(max_size=200))
def test_fuzz_arbitrary_text(text):
    _parse_or_refuse(text)


@FUZZ
@given(st.text(alphabet="0123456789+-*/^().,eEpixt ", max_size=60))
def test_fuzz_arithmetic_characters(text):
    _parse_or_refuse(text)


TOKENS = [
    "x", "t", "pi", "e", "0", "1", "2", "9", "0.5", "1e3", "10", "300", "99",
    "+", "-", "*", "/", "**", "**", "(", "(", ")", ")", ",", " ", "^",
    "sin(", "cos(", "atan2(", "max(", "min(", "exp(", "log(", "sqrt(", "floor(", "ceil(",
    "abs(", "sign(", "tanh(", "asin(", "cosh(", "sinh(",
    ".", "[", "]", "'", "=", ":", "lambda", "if", "else", "foo", "__class__", "j", "<",
]  # fmt: skip


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_fuzz_token_grammar(text):
    expr = _parse_or_refuse(text)
    if expr is None:
        return
    f = Formula(text, VARIABLES)
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. overflow in numpy's cosh
            out = f(np.array([0.3, -1.7]), 0.6)
    except FormulaError:
        return
    assert isinstance(out, np.ndarray) and out.shape == (2,)
    if f.is_constant:
        try:
            value = f.value()
        except FormulaError:
            return
        assert math.isfinite(value)


def _expressions():
    """Valid formulas paired with the same function written with numpy."""
    leaves = st.one_of(
        st.just(("x", lambda x, y: x)),
        st.just(("y", lambda x, y: y)),
        st.just(("pi", lambda x, y: np.pi)),
        st.integers(-5, 5).map(lambda k: (f"({k})", lambda x, y, k=k: k)),
        st.integers(-3000, 3000).map(lambda k: (f"{k / 1000!r}", lambda x, y, k=k: k / 1000)),
        st.just(("(x)**2", lambda x, y: x**2)),
        st.just(("y**3", lambda x, y: y**3)),
    )
    unary = {"sin": np.sin, "cos": np.cos, "tanh": np.tanh, "atan": np.arctan}

    def extend(children):
        binary = st.tuples(children, st.sampled_from("+-*"), children).map(
            lambda a: (
                f"({a[0][0]} {a[1]} {a[2][0]})",
                lambda x, y, a=a: {
                    "+": np.add,
                    "-": np.subtract,
                    "*": np.multiply,
                }[a[1]](a[0][1](x, y), a[2][1](x, y)),
            )
        )
        call = st.tuples(st.sampled_from(sorted(unary)), children).map(
            lambda a: (f"{a[0]}({a[1][0]})", lambda x, y, a=a: unary[a[0]](a[1][1](x, y)))
        )
        negate = children.map(lambda a: (f"-{a[0]}", lambda x, y, a=a: -a[1](x, y)))
        return st.one_of(binary, call, negate)

    return st.recursive(leaves, extend, max_leaves=12)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_expressions())
def test_fuzz_valid_formulas_match_numpy(pair):
    text, reference = pair
    assume(_bracket_depth(text) <= 40)
    f = Formula(text, ["x", "y"])
    x = np.linspace(-2.0, 2.0, 7)
    y = 0.7
    expected = np.broadcast_to(np.asarray(reference(x, y), dtype=float), x.shape)
    np.testing.assert_allclose(f(x, y), expected, rtol=1e-9, atol=1e-6)


# --- the sympy-free numeric form (coopgvf.model.formula.numeric) ----------------------------------


def _sympy_only(text: str, names) -> Formula:
    """The same formula through sympy alone (parse, then lambdify)."""
    return Formula.from_expr(parse(text, names), names)


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join))
def test_fuzz_numeric_form_agrees_with_sympy(text):
    """Where the numeric form is taken, sympy accepts the formula too, agrees on whether it is
    constant, and gives the same values (to rounding)."""
    from coopgvf.model.formula.evaluation import numeric_form_of

    try:
        numeric = numeric_form_of(text, VARIABLES)
    except FormulaError:
        assert _parse_or_refuse(text) is None  # the same checks refuse it
        return
    if numeric is None:
        return
    reference = _sympy_only(text, VARIABLES)  # must not raise
    assert numeric.is_constant == reference.is_constant
    if numeric.is_constant:
        assert numeric.value == pytest.approx(reference.value(), rel=1e-12, abs=1e-300)
        return
    x = np.array([-2.5, -0.4, 0.0, 0.3, 1.9, 7.0])
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = np.broadcast_to(np.asarray(numeric.evaluate(x, 0.6), dtype=float), x.shape)
        try:
            want = reference(x, 0.6)
        except FormulaError:  # sympy's form gave a complex value where ours gives nan
            assert not np.all(np.isfinite(got))
            return
    both = np.isfinite(got) & np.isfinite(want)
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(want))
    np.testing.assert_allclose(got[both], want[both], rtol=1e-9, atol=1e-12)


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=40).map("".join),
       st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=2, max_size=2))
def test_fuzz_scalar_form_equals_numpy(text, point):
    """The math evaluator of one point (the on-board controller's) gives numpy's value at
    random points, nan and inf included (where math refuses, numpy's value is returned)."""
    from coopgvf.model.formula.evaluation import numeric_form_of

    try:
        numeric = numeric_form_of(text, VARIABLES)
    except FormulaError:
        return
    if numeric is None:
        return
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        want = float(numeric.evaluate(*(np.float64(v) for v in point)))
        got = numeric.scalar(*point)
    assert type(got) is float
    if math.isnan(want):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(want, rel=1e-12, abs=1e-300)


def test_scalar_form_falls_back_to_numpy_where_math_refuses():
    with np.errstate(all="ignore"):
        assert math.isnan(Formula("log(t - 2)", ["t"]).scalar()(1.0))  # math: domain error
        assert Formula("exp(t)", ["t"]).scalar()(1e4) == math.inf  # math: overflow
        assert Formula("1/(t - 1)", ["t"]).scalar()(1.0) == math.inf  # math: zero division
        assert math.isnan(Formula("(t - 2)**0.5", ["t"]).scalar()(1.0))  # complex in Python
        assert math.isnan(Formula("sin(t)", ["t"]).scalar()(math.inf))
    g = Formula("floor(t)", ["t"]).scalar()  # no numeric form: sympy's function
    assert g(2.5) == 2.0 and type(g(2.5)) is float


@pytest.mark.parametrize("text", ["0.5*sin(t)", "1 + 0.2*t", "pi/4", "-2*cos(t)**2",
                                  "exp(-t/10)*sqrt(2)", "3"])
def test_simple_formulas_take_the_numeric_form(text):
    f = Formula(text, ["t"])
    assert f._numeric is not None and f._expr is None  # no sympy expression built
    t = np.linspace(-1, 4, 6)
    np.testing.assert_allclose(f(t), _sympy_only(text, ["t"])(t), rtol=1e-14)
    assert f.expr == parse(text, ["t"])  # built on demand, the same expression


@pytest.mark.parametrize("text", ["1/(t - t)", "log(t - t)", "floor(t)", "t**t", "min(t, 1)",
                                  "sqrt(-1)", "10**400", "0*t + 1", "(-2)**0.5*t"])
def test_formulas_needing_sympy_keep_the_sympy_form(text):
    from coopgvf.model.formula.evaluation import numeric_form_of

    assert numeric_form_of(text, ("t",)) is None


def test_numeric_formulas_pickle_and_differentiate():
    import pickle

    for f in (Formula("0.5*sin(t)", ["t"]), Formula(2.5, ["t"]), Formula("pi/4", ["t"])):
        g = pickle.loads(pickle.dumps(f))
        assert g._numeric is not None and g == f
        assert g(1.0) == f(1.0)
    assert Formula("0.5*sin(t)", ["t"]).derivative("t")(0.0) == 0.5
    assert Formula(2.5, ["t"]).expr == sympy.Float(2.5)
    with pytest.raises(FormulaError, match="not a constant: it depends on t"):
        Formula("2*t", ["t", "x"]).value()


def test_a_ring_run_imports_no_sympy_networkx_or_numba():
    """Import only what a command needs: a swarm run of simple formulas on the compiled
    kernel needs none of the three (they cost about 0.6 s of start-up together)."""
    import subprocess
    import sys

    code = (
        "import sys, tempfile\n"
        "from coopgvf.cli import main\n"
        "out = tempfile.mkdtemp()\n"
        "code = main(['run', 'ring-2d', '--set', 'ring.agents=50', '--set', 't_end=1',\n"
        "             '--no-figures', '--quiet', '--out', out + '/o'])\n"
        "print(code, [m for m in ('sympy', 'networkx', 'numba', 'scipy.sparse')\n"
        "             if m in sys.modules])\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "0 []"
