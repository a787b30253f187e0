"""depthcue: the host SDK of the depthcue stereo camera, for Python.

Connect to a camera, configure it with the same dotted paths as depthcue-ctl,
receive its frames as numpy arrays, watch its events, and render the depth cues
offline. A thin layer over the C++ host SDK (docs/SDK.md, "Python")::

    import depthcue
    with depthcue.connect("tcp://192.168.1.20:7530") as dev:
        dev.set("focus.distance_m=3")
        print(dev.get("focus.distance_m"))          # 3.0
        with dev.subscribe("enhanced", "jpeg") as sub:
            for frame in sub:
                image = frame.to_numpy()             # (H, W, 3) uint8
                print(frame.header.capture_sequence, image.shape)
                break

numpy is imported only when an array is made, so ``import depthcue`` works
without it.
"""

from ._errors import (  # noqa: F401  (the exception classes come first: the module raises them)
    Aborted,
    BadFormat,
    Error,
    FailedPrecondition,
    Internal,
    InvalidArgument,
    IoError,
    NotFound,
    PermissionDenied,
    Timeout,
    Unavailable,
)
from ._depthcue import (  # noqa: F401
    BUILT_WITH_CUDA,
    PROTOCOL_VERSION,
    __version__,
    Calibration,
    CameraIntrinsics,
    CameraModel,
    Capabilities,
    CaptureStatistics,
    CaptureStreamStatistics,
    ConnectionStatistics,
    Device,
    DeviceIdentity,
    DeviceInfo,
    DiscoveredDevice,
    Event,
    FocusStatus,
    Frame,
    FrameHeader,
    PictureWatch,
    Renderer,
    StageStatistics,
    StageTiming,
    Statistics,
    Subscription,
    SubscriptionStatistics,
    UsbCamera,
    UsbWatcher,
    config_paths,
    connect,
    discover,
    list_usb_cameras,
    read_calibration_file,
    render,
    write_side_by_side,
)

__all__ = [name for name in dir() if not name.startswith("_")]
