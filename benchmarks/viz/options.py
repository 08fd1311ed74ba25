"""What the Rerun sink logs per frame and at what resolution: a frozen options object, passed in."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

from core.errors import WheelsimError


@dataclass(frozen=True)
class RecorderOptions:
    """Resolution and content of a recording.

    Attributes:
        cloud_stride: the point cloud is taken on every ``cloud_stride``-th pixel in each direction
            (4: a 160x120 grid at 640x480; 1: every pixel).
        depth_stride: the depth image is subsampled likewise (2: 320x240); it has its own pinhole
            (``world/camera/depth``) with the scaled intrinsics.
        jpeg_quality: JPEG-compress the RGB image at this quality (1..100); None logs it raw (the file
            sink's LZ4 compresses flat-shaded renders well, and encoding costs several ms a frame).
        clean_depth: also log the noise-free depth render (``world/camera/depth/clean``).
        hfields: also draw height-field geoms (the rough surfaces laid over outdoor ramps: a
            150x60 grid, about 0.3 MiB per recording, showing millimetre roughness over the ramp
            mesh that is drawn anyway).
    """

    cloud_stride: int = 4
    depth_stride: int = 2
    jpeg_quality: int | None = None
    clean_depth: bool = False
    hfields: bool = False

    def __post_init__(self) -> None:
        for k in ("cloud_stride", "depth_stride"):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise WheelsimError(f"RecorderOptions.{k}: expected a positive integer, got {v!r}")
        q = self.jpeg_quality
        if q is not None and (isinstance(q, bool) or not isinstance(q, int) or not 1 <= q <= 100):
            raise WheelsimError(f"RecorderOptions.jpeg_quality: expected an integer 1..100 or None, got {q!r}")
        for k in ("clean_depth", "hfields"):
            if not isinstance(getattr(self, k), bool):
                raise WheelsimError(f"RecorderOptions.{k}: expected true or false, got {getattr(self, k)!r}")

    @classmethod
    def parse(cls, text: str, what: str = "rerun options") -> "RecorderOptions":
        """Options from a command-line string: comma-separated ``name=value``, e.g.
        ``cloud_stride=1,depth_stride=1,jpeg_quality=90,clean_depth=1,hfields=1``; ``""`` gives the defaults.

        Raises:
            WheelsimError: naming ``what`` and the item, for an unknown name or a bad value.
        """
        kw: dict = {}
        names = [f.name for f in fields(cls)]
        for item in filter(None, (x.strip() for x in str(text).split(","))):
            k, _, v = (s.strip() for s in item.partition("="))
            if k not in names or not v:
                raise WheelsimError(f"{what}: {item!r}: expected NAME=VALUE with NAME one of {', '.join(names)}")
            low = v.lower()
            try:
                if k in ("clean_depth", "hfields"):
                    if low not in ("1", "true", "yes", "0", "false", "no"):
                        raise ValueError(v)
                    kw[k] = low in ("1", "true", "yes")
                elif k == "jpeg_quality":
                    kw[k] = None if low in ("none", "0") else int(v)
                else:
                    kw[k] = int(v)
            except ValueError:
                raise WheelsimError(f"{what}: {item!r}: {v!r} is not a valid value for {k}") from None
        try:
            return cls(**kw)
        except WheelsimError as exc:
            raise WheelsimError(f"{what}: {exc}") from None

    def to_dict(self) -> dict:
        return asdict(self)
