"""Camera errors: each names the camera and the likely fix; leaves also inherit the matching builtin."""

from __future__ import annotations

import errno

from core.errors import DeviceError, DeviceTimeout


class CameraError(DeviceError):
    """A camera could not be opened or stopped delivering frames."""


class CameraNotFound(CameraError, FileNotFoundError):
    """No such device, file or folder."""


class CameraPermission(CameraError, PermissionError):
    """The device or file exists but this user may not open it."""


class CameraBusy(CameraError):
    """The device exists but will not stream: another program has it, or it is not a capture node."""


class CameraNoFrames(CameraError, DeviceTimeout):
    """The camera opened but delivered no frame in time."""


class CameraUnavailable(CameraError, ImportError):
    """The library this camera needs is not installed."""


def device_hint(desc: str, err: int | None) -> CameraError:
    """The error a person at the bench needs for a V4L2 device that failed with errno `err`.

    `desc` names the camera as the config does (`camera 2 (/dev/video2)`).
    """
    if err == errno.ENOENT or err == errno.ENODEV or err == errno.ENXIO:
        return CameraNotFound(f"{desc}: no such camera; check the cable and `ls /dev/video*` "
                              "(a /dev/v4l/by-id/ path survives replugging)")
    if err in (errno.EACCES, errno.EPERM):
        return CameraPermission(f"{desc}: permission denied; add yourself to the video group "
                                "(`sudo usermod -aG video $USER`, then log in again)")
    if err == errno.EBUSY:
        return CameraBusy(f"{desc}: is in use by another program (`fuser -v /dev/video*` shows which); "
                          "close it and retry")
    return CameraBusy(f"{desc}: opens but will not stream: it is probably in use by another program "
                      "(`fuser -v /dev/video*`), or it is not a capture node (USB cameras also create "
                      "metadata nodes: try the next index, `v4l2-ctl --list-devices`)")
