"""Mario QA reference, flawed: the agent sees only what blocks its way.

Idea (mistaken). "Mario's problem is getting past tubes and blocks", so the abstract state is
the obstacle bits and whether he can jump. The enemies vanish from the agent's view: a
Goomba in front and open ground in front look the same, so what it learns about jumping
over one is mixed with running on, and it keeps walking into the Goombas it cannot see.
"""


def abstract(state):
    """(can jump, obstacles): 32 abstract states."""
    return (state[0], state[7])
