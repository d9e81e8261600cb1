"""The hwm process on its platform: what ends it from outside (``stop_signals``: SIGTERM, SIGHUP,
SIGBREAK and Windows' console events, each ending a run as Stop does).

Light on purpose: the CLI's entry point, the live process and the window install the handlers
before anything heavy is imported (``hwm --help`` loads neither numpy nor h5py). It imports only
the standard library, and every layer of rig may import it.
"""
