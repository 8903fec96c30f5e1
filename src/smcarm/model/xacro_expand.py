"""A xacro file expanded into URDF text, without running what the file says.

Most lab robots are written in xacro (the PyPI package ``xacro``, ROS's macro language
for XML); `smcarm.model.urdf` expands a file whose name ends in ``.xacro`` with it before
reading the URDF. A scenario file is data, and so is the xacro file it names: loading it
must neither run code nor read files the user did not hand over. xacro 2.2.0 on its own
does both:

* ``${...}`` is Python's ``eval`` with the builtins removed and names starting ``__``
  refused -- which still reaches every class in the process
  (``python.vars(python.type)['_'+'_subclasses__'](...)``);
* ``$(eval ...)`` is ``eval`` with the real builtins (``open``, ``exec``);
* ``$(env ...)``, ``$(optenv ...)``, ``$(find ...)`` and ``$(cwd)`` read the environment,
  the working directory and the ROS package index;
* ``xacro:include`` and ``xacro.load_yaml`` open any path: absolute, ``..``, wildcards.

So smcarm runs xacro's own expansion (properties, macros, blocks, args, conditionals,
namespaces, includes, YAML) but, for the time of one expansion, replaces its expression
evaluator and everything in it that reaches outside the file:

``${...}``
    evaluated over Python's syntax tree, allowing literals (numbers, strings, lists,
    tuples, dicts), names (the file's properties and the symbols xacro defines),
    arithmetic, comparisons, ``and``/``or``/``not``, ``a if c else b``, indexing and
    slicing, ``.name`` on xacro's namespaces (``math.pi``, ``python.abs``, a namespaced
    include's properties) and on YAML data, and calls of a fixed list of functions:
    math's (not factorial, comb, perm), the pure builtins xacro offers (abs, all, any,
    bool, dict, divmod, enumerate, float, int, len, list, max, min, ord, range, repr,
    reversed, round, slice, sorted, str, sum, tuple, zip) and ``xacro.arg``,
    ``xacro.load_yaml``, ``xacro.dotify``, ``xacro.tokenize`` (separators without ``[``,
    ``]``, ``\\``: they go into a regular expression), ``xacro.abs_filename``,
    ``xacro.fatal``, ``xacro.message``/``warning``/``error`` (`XacroWarning`).
    Refused: any other call or attribute, a function passed as an argument, names
    starting ``__``, lambdas, comprehensions, f-strings, sets (their order changes from
    run to run), and results larger than `MAX_ITEMS` (``'x' * 10**10``).
``$(...)``
    ``$(arg NAME)`` (an argument given in ``xacro_args`` or declared by
    ``<xacro:arg name default>``) and ``$(dirname)`` only.
files
    the xacro file and what it includes or loads: regular files in the xacro file's
    folder or below it (symbolic links resolved), named without wildcards, each at most
    `MAX_BYTES`, at most `MAX_FILES` of them, with no ``<!DOCTYPE>`` (so no entities).
the expansion
    at most `MAX_ELEMENTS` elements and `MAX_CHARS` characters evaluated, at most
    `MAX_BYTES` of URDF.

Anything refused or failing is a ``ValueError`` of one line naming the file and the
reason. An expansion is kept until the xacro file or a file it read changes (`expand`).
"""

from __future__ import annotations

import ast
import functools
import hashlib
import math
import operator
import os
import re
import threading
import warnings
from dataclasses import dataclass
from pathlib import Path

#: The largest file read (the xacro file, an include, a YAML file) and the largest
#: expansion, in bytes (as `smcarm.scenario.schema.URDF_MAX_BYTES` for a URDF).
MAX_BYTES = 64 * 2**20
#: The most files one expansion reads.
MAX_FILES = 256
#: The most XML elements one expansion evaluates (macros called from macros...).
MAX_ELEMENTS = 100_000
#: The most characters of attributes and text one expansion evaluates.
MAX_CHARS = MAX_BYTES
#: The largest value one expression makes: characters of a string, items of a list.
MAX_ITEMS = 1_000_000
#: The most syntax-tree nodes all the expressions of one expansion evaluate.
MAX_STEPS = 20_000_000

_XACRO_NAMESPACES = ("http://www.ros.org/wiki/xacro", "http://ros.org/wiki/xacro")


class XacroWarning(UserWarning):
    """What a xacro file says while it is expanded (``xacro.warning``, redefined symbols)."""


class _Refused(Exception):
    """Something a xacro file asks for that smcarm does not do."""


def is_xacro(path) -> bool:
    """Whether smcarm expands ``path`` with xacro: its name ends in ``.xacro``."""
    return str(path).endswith(".xacro")


class XacroArgs(dict):
    """xacro arguments, name -> value (both strings); immutable, hashable (they are
    part of a frozen `smcarm.Arm`)."""

    def __hash__(self):
        return hash(tuple(sorted(self.items())))

    def _immutable(self, *args, **kwargs):
        raise TypeError("xacro arguments cannot be changed; make new ones")

    __setitem__ = __delitem__ = __ior__ = clear = pop = popitem = setdefault = update = _immutable

    def __reduce__(self):
        return XacroArgs, (dict(self),)


def check_args(name: str, value) -> XacroArgs:
    """``value`` as `XacroArgs`: a table (dict) of strings, or ValueError naming ``name``."""
    if not isinstance(value, dict):
        raise ValueError(f'{name} must be a table of strings (name = "value"), got {value!r}')
    for key, x in value.items():
        if not isinstance(key, str) or not key or any(c.isspace() for c in key) or "\0" in key:
            raise ValueError(f"{name} names {key!r}, which is no xacro argument name (a word "
                             f"without spaces)")
        if not isinstance(x, str) or "\0" in x:
            raise ValueError(f'{name}.{key} must be a string (xacro arguments are text: '
                             f'{key} = "{x}"), got {x!r}')
    return value if isinstance(value, XacroArgs) else XacroArgs(value)


@dataclass(frozen=True)
class Expansion:
    """A xacro file's URDF, and the files it was made from."""

    text: str
    #: (path relative to the xacro file's folder, SHA-256 of its bytes) of every file
    #: read, the xacro file first; None for an optional include that is absent
    sources: tuple[tuple[str, str | None], ...]
    #: (absolute path, mtime_ns, size) of each, None for an absent one: the cache's key
    stamps: tuple

    @functools.cached_property
    def digest(self) -> str:
        """SHA-256 of the URDF text."""
        return hashlib.sha256(self.text.encode()).hexdigest()


_LOCK = threading.Lock()  # xacro keeps its state in module globals
_CACHE: dict[tuple, Expansion] = {}


def expand(path, args=None) -> Expansion:
    """The URDF of xacro file ``path`` with arguments ``args`` (name -> string), by the
    module docstring's rules; ValueError of one line naming the file otherwise.

    Kept while none of the files it read changes (size or modification time)."""
    path = Path(os.path.abspath(path))
    args = check_args("xacro_args", {} if args is None else args)
    key = (str(path), tuple(sorted(args.items())))
    cached = _CACHE.get(key)
    if cached is not None and _stamps([s[0] for s in cached.stamps]) == cached.stamps:
        return cached
    try:
        import xacro
    except ImportError:
        raise ValueError(f"{path}: reading a xacro file needs the xacro package (pip install "
                         f"xacro), or expand it first: xacro {path.name} > "
                         f"{path.name[:-len('.xacro')]}") from None
    with _LOCK:
        expansion, said = _Expander(xacro, path).run(args)
    for message in said:
        warnings.warn(f"{path}: xacro: {message}", XacroWarning, stacklevel=2)
    if len(_CACHE) >= 16:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = expansion
    return expansion


def _stamps(paths) -> tuple:
    out = []
    for p in paths:
        try:
            st = os.stat(p)
            out.append((p, st.st_mtime_ns, st.st_size))
        except OSError:
            out.append((p, None, None))
    return tuple(out)


def _one_line(text) -> str:
    return " ".join(str(text).split())


# -- one expansion --------------------------------------------------------------------------


class _Expander:
    """xacro's expansion of one file with its reach replaced (module docstring)."""

    def __init__(self, xacro, path: Path):
        self.x = xacro
        self.path = path
        self.root = Path(os.path.realpath(path.parent))
        # (relative path, sha256 or None, its stamp when read: absolute path, mtime, size)
        self.files: list[tuple[str, str | None, tuple]] = []
        self.said: list[str] = []
        self.refused: str | None = None
        self.elements = self.chars = self.steps = 0
        self.calls = None

    # the expansion, and what it replaces in xacro while it runs

    def run(self, args) -> tuple[Expansion, list[str]]:
        x = self.x
        patches = {"safe_eval": self.safe_eval, "eval_extension": self.extension,
                   "get_include_files": self.include_files, "parse": self.parse,
                   "eval_all": self.counted(x.eval_all), "print_location": lambda: None,
                   "warning": self.say, "message": self.say, "error": self.say}
        needed = (*patches, "verbosity", "_global_symbols", "NameSpace", "YamlDictWrapper",
                  "YamlListWrapper", "ConstructUnits", "XacroException", "abs_filename_spec",
                  "eval_text", "init_stacks", "process_doc", "filestack", "all_includes",
                  "substitution_args_context")
        missing = [name for name in needed if not hasattr(x, name)]
        if missing:  # another xacro than the one this module was written against
            raise ValueError(f"{self.path}: the installed xacro has no {', '.join(missing)}: "
                             f"smcarm cannot expand with it safely; install xacro 2.2, or expand "
                             f"the file first (xacro {self.path.name} > arm.urdf)")
        saved = {name: getattr(x, name) for name in (*patches, "verbosity")}
        self.calls = self.callables()
        where = str(self.path)
        try:
            for name, value in patches.items():
                setattr(x, name, value)
            x.init_stacks(str(self.path))
            del x.all_includes[:]
            try:
                doc = x.parse(None, str(self.path))
                x.process_doc(doc, mappings=dict(args), verbosity=0)
                text = doc.toprettyxml(indent="  ")
            except Exception as exc:  # what xacro raises, ours among them, one line
                inside = ""
                if x.filestack and x.filestack[-1] and x.filestack[-1] != str(self.path):
                    inside = f" (in {self.relative(x.filestack[-1])})"
                raise ValueError(f"{where}: xacro: {self.reason(exc)}{inside}") from None
        finally:
            for name, value in saved.items():
                setattr(x, name, value)
            x.substitution_args_context["arg"] = {}
            x.init_stacks(None)
            del x.all_includes[:]
        if len(text.encode()) > MAX_BYTES:
            raise ValueError(f"{where}: xacro: its expansion has more than {MAX_BYTES:,} "
                             f"bytes; a URDF read by smcarm is at most that")
        expansion = Expansion(text=text, sources=tuple((rel, digest) for rel, digest, _ in self.files),
                              stamps=tuple(stamp for _, _, stamp in self.files))
        return expansion, self.said

    def reason(self, exc) -> str:
        if self.refused is not None:
            return self.refused
        if isinstance(exc, RecursionError):
            return "nested too deeply (a macro or include that calls itself?)"
        if isinstance(exc, MemoryError):
            return "out of memory"
        if type(exc).__name__ == "ExpatError":
            return f"not an XML file ({exc})"
        text = _one_line(exc)
        return text if isinstance(exc, self.x.XacroException) else f"{type(exc).__name__}: {text}"

    def refuse(self, message: str):
        if self.refused is None:
            self.refused = message
        raise _Refused(message)

    def say(self, *args, **kwargs):
        self.said.append(_one_line(" ".join(map(str, args))))
        return ""

    def counted(self, eval_all):
        def evaluate(node, macros, symbols):
            self.elements += 1
            if self.elements > MAX_ELEMENTS:
                self.refuse(f"the expansion evaluates more than {MAX_ELEMENTS:,} elements")
            attributes = node.attributes
            self.chars += sum(len(a.value) for a in attributes.values()) if attributes else 0
            self.chars += sum(len(c.data) for c in node.childNodes if c.nodeType == c.TEXT_NODE)
            if self.chars > MAX_CHARS:
                self.refuse(f"the expansion evaluates more than {MAX_CHARS:,} characters")
            return eval_all(node, macros, symbols)
        return evaluate

    # files

    def relative(self, path) -> str:
        real = os.path.realpath(path)
        return os.path.relpath(real, self.root) if self.inside(real) else str(path)

    def inside(self, real: str) -> bool:
        return Path(real).is_relative_to(self.root)

    def resolve(self, spec, what: str) -> str:
        spec = str(spec)
        if re.search(r"[*?\[]", spec):
            self.refuse(f"{what} {spec!r}: wildcards are not allowed; name each file")
        full = self.x.abs_filename_spec(spec)
        if not self.inside(os.path.realpath(full)):
            self.refuse(f"{what} {spec!r} is outside the xacro file's folder ({self.root}); "
                        f"smcarm reads files in that folder and below it only")
        return full

    def include_files(self, filename_spec, symbols):
        full = self.resolve(self.x.eval_text(filename_spec, symbols), "xacro:include of")
        self.x.all_includes.append(full)
        yield full

    def read(self, filename: str) -> bytes:
        real = os.path.realpath(filename)
        if filename != str(self.path) and not self.inside(real):
            self.refuse(f"{filename!r} is outside the xacro file's folder ({self.root})")
        if len(self.files) >= MAX_FILES:
            self.refuse(f"it reads more than {MAX_FILES} files")
        try:
            st = os.stat(real)
        except OSError:
            self.files.append((self.relative(real), None, (real, None, None)))
            raise
        if not os.path.isfile(real):
            self.refuse(f"{self.relative(real)} is not a regular file")
        if st.st_size > MAX_BYTES:
            self.refuse(f"{self.relative(real)} has {st.st_size:,} bytes; a file read by "
                        f"smcarm is at most {MAX_BYTES:,}")
        with open(real, "rb") as f:
            data = f.read(MAX_BYTES + 1)
        if len(data) > MAX_BYTES:
            self.refuse(f"{self.relative(real)} has more than {MAX_BYTES:,} bytes")
        self.files.append((self.relative(real) if filename != str(self.path) else self.path.name,
                           hashlib.sha256(data).hexdigest(), (real, st.st_mtime_ns, st.st_size)))
        return data

    def parse(self, inp, filename=None):
        """xacro.parse: a file read by `read`, parsed with no DOCTYPE allowed."""
        if inp is None:
            try:
                inp = self.read(filename)
            except OSError as e:
                self.x.filestack.pop()  # as xacro's: the file that is missing is not "in"

                class Unreadable(self.x.XacroException):  # what an optional include skips
                    def __str__(self):
                        return self.args[0]

                raise Unreadable(f"cannot read {self.relative(filename)} ({e.strerror})",
                                 exc=e) from None
        if not isinstance(inp, (bytes, str)):
            return inp
        from xml.dom import expatbuilder

        refuse = self.refuse

        class NoDoctype(expatbuilder.ExpatBuilderNS):
            def start_doctype_decl_handler(self, *args):
                refuse("a <!DOCTYPE> is not allowed in a xacro file (nor the entities it "
                       "declares)")

        return NoDoctype().parseString(inp)

    def load_yaml(self, filename):
        import yaml

        full = self.resolve(filename, "xacro.load_yaml of")
        data = self.read(full)

        class Loader(yaml.SafeLoader):
            pass

        for unit in self.x.ConstructUnits:
            Loader.add_constructor(unit.value.tag, unit.constructor)
        self.x.filestack.append(full)
        try:
            value = yaml.load(data, Loader=Loader)  # noqa: S506 -- a SafeLoader
        finally:
            self.x.filestack.pop()
        self.bounded(value)
        return self.x.YamlListWrapper.wrap(value)

    # $(...)

    def extension(self, s: str):
        words = s[2:-1].split()
        command = words[0] if words else ""
        if command == "arg" and len(words) == 2:
            try:
                return self.x.substitution_args_context["arg"][words[1]]
            except KeyError:
                raise self.x.XacroException(
                    f"undefined argument {words[1]!r} in {s}: give it in xacro_args or declare "
                    f'it with <xacro:arg name="{words[1]}" default="..."/>') from None
        if command == "dirname" and len(words) == 1:
            return os.path.dirname(os.path.abspath(self.x.filestack[-1]))
        why = {
            "find": "smcarm reads no ROS package; write the path relative to the xacro file, or "
                    "expand the file with ROS's xacro first (xacro FILE.xacro > FILE.urdf)",
            "env": "a scenario's arm may not depend on the environment; pass the value in "
                   "xacro_args and write $(arg NAME)",
            "optenv": "a scenario's arm may not depend on the environment; pass the value in "
                      "xacro_args and write $(arg NAME)",
            "eval": "it runs Python; write ${...}",
            "cwd": "a scenario's arm may not depend on the working directory; use $(dirname)",
        }.get(command, "smcarm resolves $(arg NAME) and $(dirname) only")
        self.refuse(f"{s} is not allowed: {why}")

    # ${...}

    def callables(self) -> dict[int, tuple[object, object]]:
        """id -> (the object xacro's symbols hold, what calling it runs)."""
        g = self.x._global_symbols
        out = {}

        def allow(obj, run=None):
            out[id(obj)] = (obj, obj if run is None else run)

        def bounded_range(*args):
            r = range(*args)
            if len(r) > MAX_ITEMS:
                self.refuse(f"range{args} has more than {MAX_ITEMS:,} items")
            return r

        pure = ("abs", "all", "any", "bool", "dict", "divmod", "enumerate", "float", "int", "len",
                "list", "max", "min", "ord", "repr", "reversed", "round", "slice", "sorted", "str",
                "sum", "tuple", "zip")
        python = g["python"]
        for name in pure:
            if name in python:
                allow(python[name])
        for name in ("list", "dict", "len", "str", "float", "int", "bool", "min", "max", "round"):
            allow(g[name])
        allow(g["sorted"], sorted)  # the deprecated global names: what they wrap
        allow(g["range"], bounded_range)
        allow(python["range"], bounded_range)
        for name, obj in vars(math).items():
            if callable(obj) and not name.startswith("_") and name not in ("factorial", "comb",
                                                                             "perm"):
                allow(obj)
        ns = g["xacro"]

        def tokenize(s, sep=",; ", skip_empty=True):  # sep goes into a regex's [...]
            if not isinstance(sep, str) or re.search(r"[\[\]\\]", sep):
                self.refuse(f"xacro.tokenize with separators {sep!r} (no [, ] or \\)")
            return ns["tokenize"](s, sep, skip_empty)

        for name in ("arg", "fatal", "dotify", "abs_filename"):
            allow(ns[name])
        allow(ns["tokenize"], tokenize)
        allow(g["dotify"], ns["dotify"])
        allow(g["abs_filename"], ns["abs_filename"])
        allow(ns["load_yaml"], self.load_yaml)
        allow(g["load_yaml"], self.load_yaml)
        for name in ("message", "warning", "error", "print_location"):
            allow(ns[name], self.say)
        return out

    def safe_eval(self, expr, symbols, locals=None):
        """xacro.safe_eval: ``${expr}`` by the module docstring's rules."""
        text = str(expr).strip()
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError as e:
            raise self.x.XacroException(f"invalid expression ${{{text}}} ({e.msg})") from None
        value = _Evaluate(self, symbols, text).visit(tree.body)
        self.bounded(value, text)
        return value

    def bounded(self, value, expression: str | None = None):
        """Refuse a value larger than MAX_ITEMS (strings count their characters, containers
        their items, shared ones each time they appear)."""
        budget, stack = MAX_ITEMS, [value]
        while stack:
            v = stack.pop()
            if isinstance(v, str):
                budget -= len(v)
            elif isinstance(v, (list, tuple)):
                budget -= 1 + len(v)
                stack.extend(v)
            elif isinstance(v, dict):
                budget -= 1 + len(v)
                stack.extend(v.keys())
                stack.extend(dict.values(v))
            else:
                budget -= 1
            if budget < 0:
                where = "" if expression is None else f"${{{expression}}}: "
                self.refuse(f"{where}a value of more than {MAX_ITEMS:,} items")


_BINARY = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod,
           ast.Pow: operator.pow, ast.BitAnd: operator.and_, ast.BitOr: operator.or_,
           ast.BitXor: operator.xor, ast.LShift: operator.lshift, ast.RShift: operator.rshift}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg, ast.Not: operator.not_,
          ast.Invert: operator.invert}
_COMPARE = {ast.Eq: operator.eq, ast.NotEq: operator.ne, ast.Lt: operator.lt, ast.LtE: operator.le,
            ast.Gt: operator.gt, ast.GtE: operator.ge, ast.In: lambda a, b: a in b,
            ast.NotIn: lambda a, b: a not in b, ast.Is: operator.is_, ast.IsNot: operator.is_not}
#: What operators may act on: no object of a class that defines its own operators.
_PLAIN = (int, float, complex, str, list, tuple, dict, type(None), range, slice)
_NAMES = {ast.Lambda: "a lambda", ast.ListComp: "a comprehension", ast.SetComp: "a comprehension",
          ast.DictComp: "a comprehension", ast.GeneratorExp: "a comprehension",
          ast.JoinedStr: "an f-string", ast.Set: "a set (its order changes from run to run)",
          ast.NamedExpr: "an assignment (:=)", ast.Starred: "unpacking (*)",
          ast.Await: "await", ast.Yield: "yield", ast.YieldFrom: "yield"}


class _Evaluate(ast.NodeVisitor):
    def __init__(self, expander: _Expander, symbols, text: str):
        self.e = expander
        self.x = expander.x
        self.symbols = symbols
        self.text = text

    def refuse(self, what: str):
        self.e.refuse(f"${{{self.text}}}: {what} is not allowed in a xacro expression read by "
                      f"smcarm")

    def visit(self, node):
        self.e.steps += 1
        if self.e.steps > MAX_STEPS:
            self.e.refuse(f"its expressions take more than {MAX_STEPS:,} steps")
        method = getattr(self, "visit_" + type(node).__name__, None)
        if method is None:
            self.refuse(_NAMES.get(type(node), f"{type(node).__name__} syntax"))
        return method(node)

    def plain(self, *values):
        for v in values:
            if not isinstance(v, _PLAIN):
                self.refuse(f"an operation on {type(v).__name__}")

    def visit_Constant(self, node):
        if isinstance(node.value, (bytes, type(Ellipsis))):
            self.refuse(f"the constant {node.value!r}")
        return node.value

    def visit_Name(self, node):
        if node.id.startswith("__"):
            self.refuse(f"the name {node.id!r}")
        try:
            return self.symbols[node.id]
        except KeyError:
            raise NameError(f"name {node.id!r} is not defined") from None

    def visit_Attribute(self, node):
        value = self.visit(node.value)
        if node.attr.startswith("_"):
            self.refuse(f"the attribute {node.attr!r}")
        if isinstance(value, self.x.NameSpace):
            try:
                return value[node.attr]
            except KeyError:
                raise NameError(f"name {node.attr!r} is not defined") from None
        if isinstance(value, self.x.YamlDictWrapper):
            return value[node.attr]
        self.refuse(f"'.{node.attr}' on a {type(value).__name__} (attributes of xacro's "
                    f"namespaces and of YAML data only)")

    def visit_Subscript(self, node):
        value, index = self.visit(node.value), self.visit(node.slice)
        if not isinstance(value, (str, list, tuple, dict)):
            self.refuse(f"indexing a {type(value).__name__}")
        if not isinstance(index, (int, float, str, slice, tuple, type(None))):
            self.refuse(f"an index of type {type(index).__name__}")
        return value[index]

    def visit_Slice(self, node):
        parts = [None if p is None else self.visit(p) for p in (node.lower, node.upper, node.step)]
        for p in parts:
            if p is not None and (isinstance(p, bool) or not isinstance(p, int)):
                self.refuse(f"a slice bound of type {type(p).__name__}")
        return slice(*parts)

    def visit_List(self, node):
        return [self.visit(x) for x in node.elts]

    def visit_Tuple(self, node):
        return tuple(self.visit(x) for x in node.elts)

    def visit_Dict(self, node):
        if any(k is None for k in node.keys):
            self.refuse("unpacking (**)")
        return {self.visit(k): self.visit(v) for k, v in zip(node.keys, node.values)}

    def visit_IfExp(self, node):
        return self.visit(node.body) if self.visit(node.test) else self.visit(node.orelse)

    def visit_BoolOp(self, node):
        value = None
        for operand in node.values:
            value = self.visit(operand)
            if isinstance(node.op, ast.And) != bool(value):
                return value
        return value

    def visit_UnaryOp(self, node):
        value = self.visit(node.operand)
        self.plain(value)
        return _UNARY[type(node.op)](value)

    def visit_Compare(self, node):
        left = self.visit(node.left)
        for op, right_node in zip(node.ops, node.comparators):
            right = self.visit(right_node)
            self.plain(left, right)
            if not _COMPARE[type(op)](left, right):
                return False
            left = right
        return True

    def visit_BinOp(self, node):
        a, b = self.visit(node.left), self.visit(node.right)
        self.plain(a, b)
        self.e.bounded(a, self.text)  # what '%' or sum() would print or copy item by item
        self.e.bounded(b, self.text)
        op = type(node.op)
        self.check_size(op, a, b)
        return _BINARY[op](a, b)

    def check_size(self, op, a, b):
        """Refuse an operation whose result would be larger than MAX_ITEMS."""
        def integer(v):
            return isinstance(v, int) and not isinstance(v, bool)

        seq = (str, list, tuple)
        too_big = False
        if op is ast.Mult:
            if isinstance(a, seq) and integer(b) or isinstance(b, seq) and integer(a):
                s, k = (a, b) if isinstance(a, seq) else (b, a)
                too_big = len(s) * k > MAX_ITEMS
            elif integer(a) and integer(b):
                too_big = a.bit_length() + b.bit_length() > 64 * MAX_ITEMS // 100
        elif op is ast.Add and isinstance(a, seq) and isinstance(b, seq):
            too_big = len(a) + len(b) > MAX_ITEMS
        elif op is ast.Pow and integer(a) and integer(b):
            too_big = abs(a) > 1 and b * math.log2(abs(a)) > 64 * MAX_ITEMS // 100
        elif op is ast.LShift and integer(a) and integer(b):
            too_big = b > 64 * MAX_ITEMS // 100
        elif op is ast.Mod and isinstance(a, str):
            too_big = re.search(r"%[^%a-zA-Z]*?(\*|\d{6,})", a) is not None
        if too_big:
            self.e.refuse(f"${{{self.text}}}: a value of more than {MAX_ITEMS:,} items")

    def visit_Call(self, node):
        function = self.visit(node.func)
        allowed = self.e.calls.get(id(function))
        if allowed is None or allowed[0] is not function:
            name = getattr(function, "__name__", type(function).__name__)
            self.refuse(f"calling {name!r}")
        args = [self.visit(a) for a in node.args]
        if any(k.arg is None for k in node.keywords):
            self.refuse("unpacking (**)")
        kwargs = {k.arg: self.visit(k.value) for k in node.keywords}
        for value in (*args, *kwargs.values()):
            if callable(value):
                self.refuse("a function as an argument")
            self.e.bounded(value, self.text)
        result = allowed[1](*args, **kwargs)
        self.e.bounded(result, self.text)
        return result
