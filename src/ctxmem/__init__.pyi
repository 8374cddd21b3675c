# The types of the names ctxmem/__init__.py loads on first use (see its _TOP).
from ctxmem.encoding import Detection as Detection
from ctxmem.predict import MissingReport as MissingReport
from ctxmem.runtime import GroceryReminder as GroceryReminder

__version__: str
__all__: list[str]
