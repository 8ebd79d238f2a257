"""Types of the installed rcl_interfaces.srv, written by tools/message_stubs.py."""

import array
from collections.abc import Sequence
from typing import ClassVar, Final

from rcl_interfaces.msg import (
    ListParametersResult,
    LoggerLevel,
    Parameter,
    ParameterDescriptor,
    ParameterValue,
    SetLoggerLevelsResult,
    SetParametersResult,
)

class DescribeParameters_Request:
    def __init__(
        self,
        *,
        names: Sequence[str] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def names(self) -> list[str]: ...
    @names.setter
    def names(self, value: Sequence[str]) -> None: ...

class DescribeParameters_Response:
    def __init__(
        self,
        *,
        descriptors: Sequence[ParameterDescriptor] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def descriptors(self) -> list[ParameterDescriptor]: ...
    @descriptors.setter
    def descriptors(self, value: Sequence[ParameterDescriptor]) -> None: ...

class DescribeParameters:
    Request: ClassVar[type[DescribeParameters_Request]]
    Response: ClassVar[type[DescribeParameters_Response]]

class GetLoggerLevels_Request:
    def __init__(
        self,
        *,
        names: Sequence[str] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def names(self) -> list[str]: ...
    @names.setter
    def names(self, value: Sequence[str]) -> None: ...

class GetLoggerLevels_Response:
    def __init__(
        self,
        *,
        levels: Sequence[LoggerLevel] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def levels(self) -> list[LoggerLevel]: ...
    @levels.setter
    def levels(self, value: Sequence[LoggerLevel]) -> None: ...

class GetLoggerLevels:
    Request: ClassVar[type[GetLoggerLevels_Request]]
    Response: ClassVar[type[GetLoggerLevels_Response]]

class GetParameterTypes_Request:
    def __init__(
        self,
        *,
        names: Sequence[str] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def names(self) -> list[str]: ...
    @names.setter
    def names(self, value: Sequence[str]) -> None: ...

class GetParameterTypes_Response:
    def __init__(
        self,
        *,
        types: array.array[int] | Sequence[int] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def types(self) -> array.array[int]: ...
    @types.setter
    def types(self, value: array.array[int] | Sequence[int]) -> None: ...

class GetParameterTypes:
    Request: ClassVar[type[GetParameterTypes_Request]]
    Response: ClassVar[type[GetParameterTypes_Response]]

class GetParameters_Request:
    def __init__(
        self,
        *,
        names: Sequence[str] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def names(self) -> list[str]: ...
    @names.setter
    def names(self, value: Sequence[str]) -> None: ...

class GetParameters_Response:
    def __init__(
        self,
        *,
        values: Sequence[ParameterValue] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def values(self) -> list[ParameterValue]: ...
    @values.setter
    def values(self, value: Sequence[ParameterValue]) -> None: ...

class GetParameters:
    Request: ClassVar[type[GetParameters_Request]]
    Response: ClassVar[type[GetParameters_Response]]

class ListParameters_Request:
    DEPTH_RECURSIVE: Final = 0
    def __init__(
        self,
        *,
        prefixes: Sequence[str] = ...,
        depth: int = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def prefixes(self) -> list[str]: ...
    @prefixes.setter
    def prefixes(self, value: Sequence[str]) -> None: ...
    @property
    def depth(self) -> int: ...
    @depth.setter
    def depth(self, value: int) -> None: ...

class ListParameters_Response:
    def __init__(
        self,
        *,
        result: ListParametersResult = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def result(self) -> ListParametersResult: ...
    @result.setter
    def result(self, value: ListParametersResult) -> None: ...

class ListParameters:
    Request: ClassVar[type[ListParameters_Request]]
    Response: ClassVar[type[ListParameters_Response]]

class SetLoggerLevels_Request:
    def __init__(
        self,
        *,
        levels: Sequence[LoggerLevel] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def levels(self) -> list[LoggerLevel]: ...
    @levels.setter
    def levels(self, value: Sequence[LoggerLevel]) -> None: ...

class SetLoggerLevels_Response:
    def __init__(
        self,
        *,
        results: Sequence[SetLoggerLevelsResult] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def results(self) -> list[SetLoggerLevelsResult]: ...
    @results.setter
    def results(self, value: Sequence[SetLoggerLevelsResult]) -> None: ...

class SetLoggerLevels:
    Request: ClassVar[type[SetLoggerLevels_Request]]
    Response: ClassVar[type[SetLoggerLevels_Response]]

class SetParameters_Request:
    def __init__(
        self,
        *,
        parameters: Sequence[Parameter] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def parameters(self) -> list[Parameter]: ...
    @parameters.setter
    def parameters(self, value: Sequence[Parameter]) -> None: ...

class SetParameters_Response:
    def __init__(
        self,
        *,
        results: Sequence[SetParametersResult] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def results(self) -> list[SetParametersResult]: ...
    @results.setter
    def results(self, value: Sequence[SetParametersResult]) -> None: ...

class SetParameters:
    Request: ClassVar[type[SetParameters_Request]]
    Response: ClassVar[type[SetParameters_Response]]

class SetParametersAtomically_Request:
    def __init__(
        self,
        *,
        parameters: Sequence[Parameter] = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def parameters(self) -> list[Parameter]: ...
    @parameters.setter
    def parameters(self, value: Sequence[Parameter]) -> None: ...

class SetParametersAtomically_Response:
    def __init__(
        self,
        *,
        result: SetParametersResult = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def result(self) -> SetParametersResult: ...
    @result.setter
    def result(self, value: SetParametersResult) -> None: ...

class SetParametersAtomically:
    Request: ClassVar[type[SetParametersAtomically_Request]]
    Response: ClassVar[type[SetParametersAtomically_Response]]
