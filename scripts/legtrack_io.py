"""Files for the project's Python tools (legtrack-plot, legtrack-report): YAML read with line numbers,
and files written through a temporary renamed at the end.

Copied into bin/ beside them by the build; each tool imports it from its own folder. Needs Debian's
python3-yaml (the tools check for it before importing this).

  load(path) -> the document: every mapping a LineDict (.line, .line_of(key)), every list a LineList
                (.line, .line_of(index)); YamlReadError(where, problem) for a file that cannot be read
                or is not valid YAML, `where` being "path:line:column" or the path.
  write_atomically(path, write, binary=False, make_folder=False) -> None: write(f) into a temporary
                file beside `path`, flushed and synced, renamed over `path`; WriteError(path, strerror,
                opening) when it fails (opening: the temporary could not be made), the temporary removed.
"""

import os
import tempfile

import yaml


class YamlReadError(Exception):
    def __init__(self, where, problem):
        super().__init__(f"{where}: {problem}")
        self.where, self.problem = where, problem


class LineDict(dict):
    line = 0

    def __init__(self):
        super().__init__()
        self.lines = {}

    def line_of(self, key):
        return self.lines.get(key, self.line)


class LineList(list):
    line = 0

    def __init__(self):
        super().__init__()
        self.lines = []

    def line_of(self, index):
        return self.lines[index] if index < len(self.lines) else self.line


class _Loader(yaml.SafeLoader):
    pass


def _construct_map(loader, node):
    loader.flatten_mapping(node)
    result = LineDict()
    result.line = node.start_mark.line + 1
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        result[key] = loader.construct_object(value_node, deep=True)
        result.lines[key] = key_node.start_mark.line + 1
    return result


def _construct_seq(loader, node):
    result = LineList()
    result.line = node.start_mark.line + 1
    for item in node.value:
        result.append(loader.construct_object(item, deep=True))
        result.lines.append(item.start_mark.line + 1)
    return result


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_map)
_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_seq)


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.load(f, Loader=_Loader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        raise YamlReadError(where, f"not valid YAML ({error.problem or error.context})") from None
    except (OSError, UnicodeDecodeError) as error:
        raise YamlReadError(str(path), f"cannot be read ({error})") from None


class WriteError(Exception):
    def __init__(self, path, strerror, opening):
        super().__init__(f"{path}: cannot be written ({strerror})")
        self.path, self.strerror, self.opening = path, strerror, opening


def write_atomically(path, write, binary=False, make_folder=False):
    folder = os.path.dirname(os.path.abspath(path))
    try:
        if make_folder:
            os.makedirs(folder, exist_ok=True)
        handle, temporary = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    except OSError as error:
        raise WriteError(path, error.strerror, True) from None
    try:
        with os.fdopen(handle, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8"})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except OSError as error:
        os.unlink(temporary)
        raise WriteError(path, error.strerror, False) from None
