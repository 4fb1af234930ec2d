// OWL 2 DL profile check with the OWL API (the check of `sec ontology check`).
// Usage: java -cp 'lib/*:.' ProfileCheck [--ignore-import=IRI]... FILE...
// (an import given by --ignore-import is not followed: the alignment's SOMA import, which is checked by the
// soma check with the catalog; the other imports must be among the FILEs, loaded before the importing one)
// Prints one line per violation ("VIOLATION\t<type>\t<text>") and a last line "VIOLATIONS\t<n>".
// Exit code 0 when every file is in OWL 2 DL, 1 when some violation was found, 2 when a file does not load.
import java.io.File;
import org.semanticweb.owlapi.apibinding.OWLManager;
import org.semanticweb.owlapi.io.FileDocumentSource;
import org.semanticweb.owlapi.model.IRI;
import org.semanticweb.owlapi.model.OWLOntologyLoaderConfiguration;
import org.semanticweb.owlapi.model.OWLOntology;
import org.semanticweb.owlapi.model.OWLOntologyManager;
import org.semanticweb.owlapi.profiles.OWL2DLProfile;
import org.semanticweb.owlapi.profiles.OWLProfileReport;
import org.semanticweb.owlapi.profiles.OWLProfileViolation;

public class ProfileCheck {
    public static void main(String[] args) {
        int total = 0;
        OWLOntologyManager manager = OWLManager.createOWLOntologyManager();
        OWLOntologyLoaderConfiguration config = new OWLOntologyLoaderConfiguration();
        for (String name : args) {
            if (name.startsWith("--ignore-import=")) {
                config = config.addIgnoredImport(IRI.create(name.substring("--ignore-import=".length())));
                continue;
            }
            OWLOntology ontology;
            try {
                ontology = manager.loadOntologyFromOntologyDocument(new FileDocumentSource(new File(name)), config);
            } catch (Exception e) {
                System.out.println("ERROR\t" + name + "\t" + String.valueOf(e.getMessage()).replaceAll("\\s+", " "));
                System.exit(2);
                return;
            }
            OWLProfileReport report = new OWL2DLProfile().checkOntology(ontology);
            for (OWLProfileViolation v : report.getViolations()) {
                System.out.println("VIOLATION\t" + v.getClass().getSimpleName() + "\t"
                        + v.toString().replaceAll("\\s+", " "));
                total++;
            }
            System.out.println("AXIOMS\t" + name + "\t" + ontology.getAxiomCount());
        }
        System.out.println("VIOLATIONS\t" + total);
        System.exit(total == 0 ? 0 : 1);
    }
}
