; A slot without a default gets CLIPS's derived one: a value of the first type the slot takes, of
; symbol, string, integer and float, the first of that type its allowed values list, else a
; number's range's low end, else the type's zero; a multislot that value as many times as its
; least cardinality.
(deftemplate p (slot a (allowed-values 1 2)) (slot n (allowed-integers 1 2)) (slot c (allowed-lexemes "x" y)) (slot h (range 5 10)) (multislot k (cardinality 2 3)) (multislot l (type INTEGER) (cardinality 2 3)))
(deftemplate q (slot s (allowed-values open closed)) (slot t (type INTEGER) (range 5 10)) (slot u (type FLOAT) (allowed-floats 2.5 3.5)) (slot v (allowed-symbols x y)) (slot w (type SYMBOL STRING) (allowed-strings "s")) (slot x (type INTEGER FLOAT) (range 2.5 9)) (slot y (type NUMBER)) (slot z (allowed-values "str" sym)) (multislot m (type STRING) (cardinality 1 2)) (slot o (allowed-numbers 3 4.0)) (slot r (type LEXEME)) (slot g (type STRING) (allowed-strings "a" "b")))
(assert (p))
(assert (q))
(facts)
(exit)
