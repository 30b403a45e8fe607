"""cli: the `mjxcpg` command, a thin layer over the library.

May import: every layer; nothing imports it.
"""
