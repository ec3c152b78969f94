"""Errors a user can cause and fix: printed as one line by the CLI, never a traceback."""


class UserError(Exception):
    """A mistake in input, parameters or command line; the message names the culprit."""


def did_you_mean(word: str, choices: list[str] | tuple[str, ...]) -> str:
    """``" (did you mean X?)"`` naming the choices closest to ``word`` (difflib), else all of them."""
    import difflib

    close = difflib.get_close_matches(word, list(choices), n=3, cutoff=0.7)
    if close:
        return f" (did you mean {' or '.join(close)}?)"
    return f" (choose from {', '.join(choices)})"
