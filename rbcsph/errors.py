"""The errors a user can fix: each is reported as one line and exit code 2 (docs/robustness.md)."""


class UserError(Exception):
    """A problem the user can fix (a case, an option, a run directory): one line, exit 2."""


class DamagedFile(UserError):
    """A file of a run directory that cannot be read back: names the file and what is wrong."""

    def __init__(self, path, problem: str):
        super().__init__(f"{path}: {problem}")
        self.path, self.problem = str(path), problem
