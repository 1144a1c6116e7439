"""The handlers of the ``ur5-hd`` commands, one module per stage.

:mod:`ur5_hd.cli` parses the arguments and turns errors into one line; each handler
``cli_<command>(args)`` here loads the scenario, calls the stage's library functions, writes
its folder through :func:`ur5_hd.io.staged_output_dir` and prints the stage's text
(:mod:`ur5_hd.outputs.text`):

* :mod:`.model` -- ``model`` and ``info``;
* :mod:`.ik` -- ``ik``;
* :mod:`.identify` -- ``identify inertia|gravity``;
* :mod:`.simulate` -- ``simulate`` (:mod:`ur5_hd.pipeline`);
* :mod:`.outputs` -- ``plot``, ``render`` and ``view``;
* :mod:`.schema` -- ``schema``: the JSON Schema of the robot, scenario and sweep files;
* :mod:`.parallel` -- the forked workers the commands hand the library functions.
"""
