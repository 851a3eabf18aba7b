"""teleop-bag: look inside a recorded teleop MCAP bag, one module per verb (as ros2bag does).

``cli`` is the dispatcher; each verb is a module of this package with

* ``HELP``: the one-line help of the verb,
* ``add_parser(subparsers) -> parser``: its parser (``subparsers.add_parser(NAME, ...)``),
* ``run(args) -> int``: the verb, returning an exit status (:class:`teleop_scenario.cli.Exit`)
  and raising a known error (BagError, ConfigError, BadInput) for a one-line message.

Adding a verb is adding its module and its name to :data:`teleop_analysis.bag.cli.VERBS`.
A missing, empty, truncated or non-MCAP bag is a one-line error on stderr and exit status 2.
"""
