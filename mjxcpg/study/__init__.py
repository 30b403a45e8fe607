"""study: many searches and what they show. The comparison (config, runner, results, text,
figure), rank tests, the floor panel (transfer), robustness, the uniform sweep, contact
fidelity and the speed bench.

May import: `search` and every layer below it.
"""
