"""Outputs of a run folder: figures, headless video, the run report and the viewer.

* :mod:`ur5_hd.outputs.run` -- load and check a run folder written by ``ur5-hd simulate``;
* :mod:`ur5_hd.outputs.plots` -- ``plot_run(run_dir)``: PNG figures into ``run_dir/figures/``;
* :mod:`ur5_hd.outputs.video` -- ``render_run(run_dir)``: ``run_dir/video.mp4`` (H.264);
* :mod:`ur5_hd.outputs.report` -- ``write_report(run_dir)``: ``run_dir/report.md``;
* :mod:`ur5_hd.outputs.text` -- the text the commands print (IK check, controller design,
  metrics summary);
* :mod:`ur5_hd.outputs.gl` -- the headless OpenGL backend choice (``MUJOCO_GL``).

The ``plot``, ``render`` and ``view`` commands are :mod:`ur5_hd.commands.outputs`.

Nothing is imported here, so that :mod:`ur5_hd.outputs.gl` can run before MuJoCo is imported.
"""
