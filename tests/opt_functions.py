"""Standard test functions for the optimizer tests, batched over leading axes."""


def sphere(x):
    return (x**2).sum(-1)


def rosenbrock(x):
    return (100 * (x[..., 1:] - x[..., :-1] ** 2) ** 2 + (1 - x[..., :-1]) ** 2).sum(-1)


def scan_runner(opt, params, f, gens):
    """Jitted ``carry=(key, state) -> (carry, best cost per generation)`` over ``gens`` ask/tell rounds."""
    import jax

    def body(carry, _):
        key, state = carry
        key, k = jax.random.split(key)
        x, state = opt.ask(k, state, params)
        fx = f(x)
        state, _ = opt.tell(state, x, fx, params)
        return (key, state), fx.min()

    return jax.jit(lambda carry: jax.lax.scan(body, carry, None, length=gens))
