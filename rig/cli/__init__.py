"""The ``hwm`` command line: the entry point and its parser (``main``), what every command
shares (``support``: the parser whose errors are one line, NAME=VALUE options, JSON output;
``progress``; ``model_compile``, the notice before the model's first compile) and one module a
command (``commands/``). It may import every package of ``rig/`` and the layers below; nothing
of ``rig/`` imports it, and only it imports its commands. ``hwm --help`` imports no command."""
