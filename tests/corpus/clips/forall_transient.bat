; forall_transient: a fact that both joins a forall's first pattern and satisfies its second
; (here the inner `not` is newer): the rule's activation neither goes nor comes back, as in CLIPS;
; then facts that first break and then restore the forall
(deftemplate task (slot name) (multislot after) (slot done (default no)))
(defrule ready
   (task (name ?n) (after $?deps) (done no))
   (forall (task (name ?d&:(member$ ?d ?deps))) (task (name ?d) (done yes)))
   =>
   (printout t ?n " is ready" crlf))
(watch activations)
(reset)
(assert (task (name b) (after a)))
(assert (task (name c) (after a b)))
(assert (task (name a) (done yes)))
(assert (task (name b) (done yes)))
(assert (task (name d) (after a b)))
(run)
(exit)
