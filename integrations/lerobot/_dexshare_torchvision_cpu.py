"""Let ``import torchvision`` finish in ``.venv-lerobot`` (torch 2.13 CPU + PyPI's torchvision, built for CUDA torch).

PyPI's Linux torchvision wheels link their C++ ops against CUDA torch (``libtorch_cuda.so``), which the CPU torch
wheel lacks, so ``torchvision._C`` cannot load; torchvision runs without it (``extension._has_ops() is False``),
except that ``_meta_registrations`` registers fake kernels for the ``torchvision::nms`` / ``qnms`` schemas
unconditionally, and the import fails. ``lerobot-record`` imports torchvision at start-up, before any plugin.
``make test-lerobot`` copies this module and a ``.pth`` line importing it into ``.venv-lerobot``: at the first
``import torchvision`` (only then: no start-up cost) it declares those two schemas when torch has no CUDA
library. No torchvision C++ op is called by a dataset of images in parquet (``--dataset.video=false``); calling
one would raise ("no kernel"), never compute a wrong answer.
"""

import importlib.abc
import sys


class _DeclareTorchvisionSchemas(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name != "torchvision":
            return None
        sys.meta_path.remove(self)
        import pathlib

        import torch

        if not any(pathlib.Path(torch.__file__).parent.joinpath("lib").glob("libtorch_cuda*")):
            lib = torch.library.Library("torchvision", "DEF")
            lib.define("nms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
            lib.define("qnms(Tensor dets, Tensor scores, float iou_threshold) -> Tensor")
            globals()["_LIB"] = lib  # kept alive for the process
        return None  # the normal finders import torchvision


if not any(isinstance(f, _DeclareTorchvisionSchemas) for f in sys.meta_path):
    sys.meta_path.insert(0, _DeclareTorchvisionSchemas())
