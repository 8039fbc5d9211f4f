"""Blocks: the controllers, plants, substructures and sensors of the closed loop.

A lab's own block is a class in a Python file (see ``docs/extending.md``)::

    from rths.blocks import BlockParams, ControllerBlock

The protocol is :mod:`rths.blocks.protocol`; the loop that composes blocks,
:mod:`rths.blocks.compose`; rths's own blocks, :mod:`rths.blocks.builtin`.
"""

from .protocol import BlockParams, Context, ControllerBlock, PlantBlock, SensorBlock, SubstructureBlock  # noqa: F401 - re-exported
