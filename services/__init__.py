"""waggle's services, one package each."""
