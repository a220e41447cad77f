"""RoboNet Hub: the upload service, its automated quality checks, storage and web pages."""

from robonet.hub.checks import CheckConfig, CheckResult, Report, check_bytes, check_file

__all__ = ["CheckConfig", "CheckResult", "Report", "check_bytes", "check_file"]
