"""model: the NAO robot. Joint and body names, the asset files, loading a model file and
checking that it is the NAO the walk needs.

May import: `runtime` (and `mjxcpg.errors`, `mjxcpg.validate`).
"""
