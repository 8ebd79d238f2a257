"""Types of the installed diagnostic_msgs.srv, written by tools/message_stubs.py."""

from collections.abc import Sequence
from typing import ClassVar

from diagnostic_msgs.msg import DiagnosticStatus

class AddDiagnostics_Request:
    def __init__(
        self,
        *,
        load_namespace: str = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def load_namespace(self) -> str: ...
    @load_namespace.setter
    def load_namespace(self, value: str) -> None: ...

class AddDiagnostics_Response:
    def __init__(
        self,
        *,
        success: bool = ...,
        message: str = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def success(self) -> bool: ...
    @success.setter
    def success(self, value: bool) -> None: ...
    @property
    def message(self) -> str: ...
    @message.setter
    def message(self, value: str) -> None: ...

class AddDiagnostics:
    Request: ClassVar[type[AddDiagnostics_Request]]
    Response: ClassVar[type[AddDiagnostics_Response]]

class SelfTest_Request:
    def __init__(self) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...

class SelfTest_Response:
    def __init__(
        self,
        *,
        id: str = ...,
        passed: bytes = ...,
        status: Sequence[DiagnosticStatus] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def id(self) -> str: ...
    @id.setter
    def id(self, value: str) -> None: ...
    @property
    def passed(self) -> bytes: ...
    @passed.setter
    def passed(self, value: bytes) -> None: ...
    @property
    def status(self) -> list[DiagnosticStatus]: ...
    @status.setter
    def status(self, value: Sequence[DiagnosticStatus]) -> None: ...

class SelfTest:
    Request: ClassVar[type[SelfTest_Request]]
    Response: ClassVar[type[SelfTest_Response]]
