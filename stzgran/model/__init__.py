"""The model: the STZ theory's rates, stresses and closed forms (:mod:`.stz`), and the
closed-form H_stop laws it is compared with (:mod:`.empirical`). Nothing here discretises.
"""
