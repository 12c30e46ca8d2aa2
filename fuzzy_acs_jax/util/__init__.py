"""Shared infrastructure: argument checks, provenance and atomic writes, the compile cache."""

from .checks import (
    check_bool,
    check_choice,
    check_int,
    check_range,
    check_type,
    float_leaf,
    pytree_dataclass,
    range_text,
)
from .compile_cache import (
    ENV,
    OFF_VALUES,
    TRACED_SUBDIR,
    CacheEvents,
    cache_dir,
    compiled,
    default_cache_dir,
    disable_compile_cache,
    disabled_by_env,
    enable_compile_cache,
    enabled_dir,
    help_text,
    persistent_cache_on,
    register_result_type,
    source_digest,
    traced_path,
)
from .records import finite_or_none, git_commit, provenance, read_toml, versions, write_json_atomic

__all__ = [
    "CacheEvents", "ENV", "OFF_VALUES", "TRACED_SUBDIR", "cache_dir", "check_bool", "check_choice", "check_int",
    "check_range", "check_type", "compiled", "default_cache_dir", "disable_compile_cache", "disabled_by_env",
    "enable_compile_cache", "enabled_dir", "finite_or_none", "float_leaf", "git_commit", "help_text",
    "persistent_cache_on", "provenance", "pytree_dataclass", "range_text", "register_result_type",
    "read_toml", "source_digest", "traced_path", "versions", "write_json_atomic"
]
