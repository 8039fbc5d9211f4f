"""The config's record of a user's block (``{block: FILE.py:CLASS, ...}`` once resolved): a leaf
module, so that the config models of every kind (rths.controllers, rths.plant, rths.sensors) name
it without importing the blocks (:mod:`rths.blocks.user` resolves and checks it)."""

from typing import Literal

from pydantic import BaseModel, Field

from .model_base import STRICT_MODEL

USER_BLOCK_TYPE = "block"


class UserBlockSpec(BaseModel):
    """A user's block, resolved (written by the config loader, read by the workers)."""

    model_config = STRICT_MODEL
    type: Literal["block"]
    block: str = Field(description="the reference as written: FILE.py:CLASS or an entry-point name")
    path: str = Field(description="the resolved Python file that defines the block")
    cls: str = Field(description="the class name in that file")
    sha256: str = Field(description="digest of the file (a changed block is recomputed)")
    params: dict = Field(default_factory=dict, description="parameters, validated by the block's Params")


__all__ = ["USER_BLOCK_TYPE", "UserBlockSpec"]
