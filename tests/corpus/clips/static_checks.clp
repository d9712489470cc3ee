;; static_checks: slot facets CLIPS checks of literals, default-dynamic slots in deffacts
(deftemplate emp
  (slot name (type SYMBOL) (default ?NONE))
  (slot id (default-dynamic (gensym*)))
  (slot dept (default ?DERIVE))
  (slot salary (type INTEGER FLOAT) (default 1000))
  (slot level (allowed-values junior senior) (default junior))
  (multislot skills (default c lisp))
  (multislot tags))
(deffacts staff (emp (name ann)) (emp (name bob) (salary 2000.5) (skills)))
(defrule show
  (emp (name ?n) (id ?i) (dept ?d) (salary ?s) (level ?l) (skills $?k) (tags $?t))
  =>
  (printout t ?n " " (symbolp ?i) " [" ?d "] " ?s " " ?l " " ?k " " (length$ ?t) crlf))
(defrule promote
  (declare (salience -1))
  ?e <- (emp (name ann) (level junior))
  =>
  (modify ?e (level senior) (skills rust go) (tags a b c)))
