; deftemplate defaults: ?DERIVE (from the allowed values, else the range, else the type), ?NONE
; given a value at assert, a multislot's list default, default-dynamic evaluated at each assert (a
; command's or a rule's), and expressions in a command's assert.
(deftemplate job
   (slot id (default ?NONE))
   (slot state (type SYMBOL) (default ?DERIVE))
   (slot pri (type INTEGER) (default ?DERIVE))
   (slot colour (allowed-values red green) (default ?DERIVE))
   (slot w (type FLOAT) (range 1.5 9.0) (default ?DERIVE))
   (multislot tags (default new open)))
(assert (job (id a)))
(assert (job (id b) (pri 3) (tags)))
(deftemplate ticket (slot n (default-dynamic (gensym))) (slot at (default-dynamic (+ 1 ?*t*))))
(defglobal ?*t* = 10)
(assert (ticket) (ticket (n mine)))
(bind ?*t* 20)
(assert (ticket))
(defrule issue (job (id ?i)) => (assert (ticket (at ?i))))
(run)
(assert (sum (+ 1 2) (str-cat a b)) (job (id (sym-cat c 1))))
(facts)
(exit)
