"""The command-line reference of the docs, generated from the argument parser itself.

Two directives, each taking the parser's factory as ``module:function``::

    .. cli-commands:: parashock.cli:build_parser

       a list of the sub-commands with their one-line help, each a link to its
       section of the reference;

    .. cli-reference:: parashock.cli:build_parser

       the program and then a section per sub-command: its description, its usage
       and every argument, group by group, with its help: what ``parashock COMMAND
       --help`` prints, each option a ``.. option::`` entry (``:option:`parashock
       import --force```).

The reStructuredText is made by plain functions (:func:`reference_rst`,
:func:`commands_rst`) that need neither Sphinx nor docutils, so that the tests
check the text itself against the parser (``tests/test_cli_docs.py``); the
directives insert it into the page as if it were written there. Help texts are
escaped (``m_l |f|`` is no substitution, ``--out`` no dash, ``'0.9'`` no curly
quotes): the page shows them as ``--help`` does.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

__all__ = [
    "load_parser",
    "subcommands",
    "option_strings",
    "escape",
    "usage",
    "label",
    "commands_rst",
    "reference_rst",
    "setup",
]

#: width of the usage blocks, whatever the terminal the docs are built in
USAGE_WIDTH = 80
#: underline of a sub-command's section (the page's own sections use = and -)
SECTION_UNDERLINE = "~"


def load_parser(spec: str) -> argparse.ArgumentParser:
    """The parser that ``"module:function"`` builds."""
    module, _, function = spec.partition(":")
    if not module or not function:
        raise ValueError(f"expected 'module:function', found {spec!r}")
    return getattr(importlib.import_module(module), function)()


def _subparsers_action(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action
    return None


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The sub-commands' parsers by name, in the order ``--help`` lists them."""
    action = _subparsers_action(parser)
    if action is None:
        return {}
    listed = [choice.dest for choice in action._choices_actions]
    return {name: action.choices[name] for name in listed}


def _help_of_command(parser, name: str) -> str:
    for choice in _subparsers_action(parser)._choices_actions:
        if choice.dest == name:
            return choice.help or ""
    return ""


def option_strings(parser: argparse.ArgumentParser) -> list[str]:
    """Every option string of ``parser`` (``-h``, ``--help``, ``--out``...)."""
    return [opt for action in parser._actions for opt in action.option_strings]


def _formatter(parser):
    return argparse.HelpFormatter(prog=parser.prog, width=USAGE_WIDTH)


def escape(text: str) -> str:
    """``text`` as reStructuredText that reads back as ``text``, whitespace joined.

    Every character but letters, digits and spaces is backslash-escaped: no inline
    markup (``*``, ``|f|``, ```...```, ``word_``), no list or directive at the start,
    and no smart quotes or dashes (``--out`` stays two hyphens).
    """
    text = " ".join(text.split())
    return "".join(c if c.isalnum() or c == " " else "\\" + c for c in text)


def usage(parser: argparse.ArgumentParser) -> str:
    """The usage ``parser --help`` prints, at :data:`USAGE_WIDTH` columns."""
    formatter = _formatter(parser)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups)
    return formatter.format_help().strip()


def label(name: str | None = None) -> str:
    """The reference label of a sub-command's section (of the program's: ``None``)."""
    return "cli-reference-program" if name is None else f"cli-reference-{name}"


def _help(formatter, action) -> str:
    if not action.help or action.help == argparse.SUPPRESS:
        return ""
    return formatter._expand_help(action)


def _literal(text: str) -> list[str]:
    return [".. code-block:: text", ""] + [f"   {line}" for line in text.splitlines()]


def _arguments(parser) -> list[str]:
    """The argument groups of ``parser``, each option an ``.. option::`` entry."""
    formatter = _formatter(parser)
    lines = [f".. program:: {parser.prog}", ""]
    for group in parser._action_groups:
        actions = [
            a
            for a in group._group_actions
            if a.help != argparse.SUPPRESS and not isinstance(a, argparse._SubParsersAction)
        ]
        if not actions:
            continue
        lines += [f".. rubric:: {escape(group.title)}", ""]
        if group.description:
            lines += [escape(group.description), ""]
        for action in actions:
            lines += [f".. option:: {formatter._format_action_invocation(action)}", ""]
            text = _help(formatter, action)
            if text:
                lines += [f"   {escape(text)}", ""]
    return lines


def commands_rst(parser: argparse.ArgumentParser) -> str:
    """A list of the sub-commands, each a link to its section and its help."""
    lines = []
    for name in subcommands(parser):
        link = f":ref:`{parser.prog} {name} <{label(name)}>`"
        lines.append(f"- {link}: {escape(_help_of_command(parser, name))}")
    return "\n".join(lines) + "\n"


def reference_rst(parser: argparse.ArgumentParser) -> str:
    """The reference of the program and of every sub-command, as reStructuredText."""
    lines = [f".. _{label()}:", ""]
    title = parser.prog
    lines += [title, SECTION_UNDERLINE * len(title), ""]
    if parser.description:
        lines += [escape(parser.description), ""]
    lines += _literal(usage(parser)) + [""]
    lines += ["Commands:", "", commands_rst(parser)]
    lines += _arguments(parser)
    for name, sub in subcommands(parser).items():
        title = sub.prog
        lines += [f".. _{label(name)}:", "", title, SECTION_UNDERLINE * len(title), ""]
        description = sub.description or _help_of_command(parser, name)
        if description:
            lines += [escape(description), ""]
        lines += _literal(usage(sub)) + [""]
        lines += _arguments(sub)
        if sub.epilog:
            lines += [escape(sub.epilog), ""]
    return "\n".join(lines) + "\n"


# -------------------------------------------------------------------------- Sphinx


def _source_files(spec: str) -> list[Path]:
    """The files of the parser's package, so that a change of an option rebuilds."""
    module = importlib.import_module(spec.partition(":")[0])
    path = Path(module.__file__)
    return sorted(path.parent.glob("*.py")) if path.name == "__init__.py" else [path]


def _directive(render):
    from docutils.parsers.rst import Directive
    from docutils.statemachine import StringList

    class CliDirective(Directive):
        required_arguments = 1
        has_content = False

        def run(self):
            spec = self.arguments[0]
            try:
                text = render(load_parser(spec))
            except Exception as exc:  # any failure: the directive's error, named
                raise self.error(f"cannot build the parser {spec!r}: {exc}") from exc
            env = self.state.document.settings.env
            for path in _source_files(spec) + [Path(__file__)]:
                env.note_dependency(str(path))
            source = f"<{self.name} {spec}>"
            # inserted as if written in the page: its sections nest under the page's
            self.state_machine.insert_input(
                StringList(text.splitlines(), source=source), source
            )
            return []

    return CliDirective


def setup(app):
    """Register ``cli-commands`` and ``cli-reference``."""
    app.add_directive("cli-commands", _directive(commands_rst))
    app.add_directive("cli-reference", _directive(reference_rst))
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
