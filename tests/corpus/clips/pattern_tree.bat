; A fact visits its template's alpha nodes in CLIPS's pattern-tree order: newest first, but a
; pattern whose tests are the start of another's goes before it (push and peek leave `items`
; unrestricted, so their `(name s1)` node is above pop's and pop-empty's length tests). The
; order decides which of the activations one modify makes fires first.
(deftemplate stack (slot name) (multislot items))
(deffacts init (stack (name s1) (items)) (op push 1) (op push 2) (op pop) (op peek) (op push 3) (op pop) (op pop) (op pop))
(defrule push
  ?o <- (op push ?x)
  ?s <- (stack (name s1) (items $?rest))
  =>
  (retract ?o)
  (modify ?s (items ?x ?rest))
  (printout t "push " ?x crlf))
(defrule pop
  ?o <- (op pop)
  ?s <- (stack (name s1) (items ?top $?rest))
  =>
  (retract ?o)
  (modify ?s (items ?rest))
  (printout t "pop " ?top crlf))
(defrule pop-empty
  ?o <- (op pop)
  (stack (name s1) (items))
  =>
  (retract ?o)
  (printout t "pop on empty stack" crlf))
(defrule peek
  ?o <- (op peek)
  (stack (name s1) (items $?rest))
  =>
  (retract ?o)
  (printout t "peek " ?rest crlf))
(reset)
(run)
(set-strategy breadth)
(reset)
(run)
(clear)
; A slot test shared as the first node of deeper patterns, the oldest one deepest.
(deftemplate job (slot kind) (slot size) (slot owner))
(defrule big-mine (job (kind print) (size big) (owner me)) => (printout t "big mine" crlf))
(defrule any-print (job (kind print)) => (printout t "any print" crlf))
(defrule small (job (kind print) (size small)) => (printout t "small print" crlf))
(defrule big (job (kind print) (size big)) => (printout t "big print" crlf))
(set-strategy depth)
(reset)
(assert (job (kind print) (size big) (owner me)))
(assert (job (kind print) (size small) (owner you)))
(run)
(clear)
; A queue: patterns on the front, the back, and the empty queue of one multislot.
(deftemplate queue (slot id) (multislot items) (slot count (default 0)))
(deftemplate task (slot name) (slot prio (default 5)))
(deffacts start (queue (id main)) (task (name a) (prio 3)) (task (name b)) (task (name c) (prio 9)) (task (name d) (prio 3)))
(defrule enqueue
  ?t <- (task (name ?n) (prio ?p))
  ?q <- (queue (id main) (items $?all) (count ?c))
  (not (task (prio ?p2&:(> ?p2 ?p))))
  =>
  (retract ?t)
  (modify ?q (items ?all ?n) (count (+ ?c 1)))
  (printout t "enqueued " ?n " prio " ?p crlf))
(defrule show-last
  (queue (id main) (items $? ?last))
  =>
  (printout t "last is " ?last crlf))
(defrule show-first
  (queue (id main) (items ?first $?))
  =>
  (printout t "first is " ?first crlf))
(defrule drain
  (declare (salience -5))
  ?q <- (queue (id main) (items ?x $?rest) (count ?c&:(> ?c 3)))
  =>
  (modify ?q (items ?rest))
  (printout t "served " ?x crlf))
(defrule empty
  (declare (salience -5))
  (queue (id main) (items) (count ?c&~0))
  =>
  (printout t "queue empty after " ?c crlf))
(reset)
(run)
(exit)
