"""Fidelity "auto": the cheapest model accurate enough for the scene, handed over during the run
(`model.AutoPendulum`), and the state maps between the models (`handover`)."""
