"""cli: the `mjxcpg` command, a thin layer over the library.

`main` is the entry point and error boundary, `parser` the argument parser, `commands` and
`walks` the commands it dispatches to.

May import: every layer; nothing imports it.
"""
