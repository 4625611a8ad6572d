

def test_a_numpy_number_reads_as_a_number_in_a_message():
    """Under numpy 2 a refusal read "process.floor (order 7) = np.float64(0.399) is not allowed" in spec.json."""
    import numpy as np

    from surrogate.errors import InvalidInputError

    assert str(InvalidInputError("x", np.float64(0.399), "no")) == "x = 0.399 is not allowed: no"
    assert str(InvalidInputError("k", np.int64(7), "no")) == "k = 7 is not allowed: no"
