; save-facts writes a string's quotes and backslashes escaped, so that load-facts reads the
; string back as it was.
(deftemplate note (slot text) (multislot parts))
(assert (q "say \"hi\""))
(assert (note (text "a\\b") (parts "x\"y" plain "")))
(save-facts "save_facts_strings.tmp")
(reset)
(load-facts "save_facts_strings.tmp")
(facts)
(do-for-all-facts ((?n note)) TRUE (printout t ?n:text " " (str-length ?n:text) crlf))
(remove "save_facts_strings.tmp")
(exit)
