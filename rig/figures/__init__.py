"""What the rig draws and writes as pictures: one hue per quantity and the measured/model style
pair for the window, ``hwm plot`` and ``hwm paper`` (``style``), a PNG through the shared output
opener (``files``), a run's figures (``run_figures``), and the paper's study and report
(``paper_report/``). It may import ``rig.replay`` (the replayed or stored run it draws),
``rig.fit``, ``rig.config``, ``rig.analysis`` and ``rig.output_files``; not the CLI."""
