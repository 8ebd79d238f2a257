"""Types of the installed rosgraph_msgs.msg, written by tools/message_stubs.py."""

from builtin_interfaces.msg import Time

class Clock:
    def __init__(
        self,
        *,
        clock: Time = ...,
    ) -> None: ...
    @classmethod
    def get_fields_and_field_types(cls) -> dict[str, str]: ...
    @property
    def clock(self) -> Time: ...
    @clock.setter
    def clock(self, value: Time) -> None: ...
