"""Types of the installed sensor_msgs.srv, written by tools/message_stubs.py."""

from typing import ClassVar

from sensor_msgs.msg import CameraInfo

class SetCameraInfo_Request:
    def __init__(
        self,
        *,
        camera_info: CameraInfo = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def camera_info(self) -> CameraInfo: ...
    @camera_info.setter
    def camera_info(self, value: CameraInfo) -> None: ...

class SetCameraInfo_Response:
    def __init__(
        self,
        *,
        success: bool = ...,
        status_message: str = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def success(self) -> bool: ...
    @success.setter
    def success(self, value: bool) -> None: ...
    @property
    def status_message(self) -> str: ...
    @status_message.setter
    def status_message(self, value: str) -> None: ...

class SetCameraInfo:
    Request: ClassVar[type[SetCameraInfo_Request]]
    Response: ClassVar[type[SetCameraInfo_Response]]
