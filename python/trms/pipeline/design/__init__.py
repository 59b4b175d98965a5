"""``trms design``: the input of the next rig run that best separates two explanations of a log
(docs/design.md). Modules: :mod:`~trms.pipeline.design.rivals` (the explanations),
:mod:`~trms.pipeline.design.criterion` (the T-optimal criterion), :mod:`~trms.pipeline.design.signal`
(the held levels), :mod:`~trms.pipeline.design.limits`, :mod:`~trms.pipeline.design.search` (the
optimiser), :mod:`~trms.pipeline.design.plan` (the whole), :mod:`~trms.pipeline.design.files` and
:mod:`~trms.pipeline.design.figure` (the outputs)."""
