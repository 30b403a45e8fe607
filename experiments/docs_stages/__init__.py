"""The stages of `experiments/make_docs.py`: one module per stage, each with `run(fresh)`.

`common` holds the helpers the stages share (running `mjxcpg`, Markdown tables, writing a
generated block into its docs page); `comparison` runs and describes a multi-seed comparison
(the compare, walk and bo_repeats stages).
"""
