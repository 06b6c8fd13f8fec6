"""The stages tumbench runs per episode: data -> segment -> evaluate -> report."""

#: The values of ``stage``: one stage (and those before it), or ``all``. ``data`` fetches, verifies
#: and parses only (:func:`pipeline.stages.data.run_data_stage`); the others go through
#: :func:`pipeline.stages.runner.run_stages`.
STAGES = ("data", "segment", "evaluate", "report", "all")
