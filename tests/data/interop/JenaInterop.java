// What Apache Jena makes of our files (tests/test_interop.py runs it with the jars of bench/_fuseki.py):
//   java -cp JARS JenaInterop.java rdfxml IN OUT        Jena reads IN (any RDF syntax) and writes OUT as RDF/XML
//   java -cp JARS JenaInterop.java shacl SHAPES DATA    Jena SHACL validates DATA with SHAPES alone; prints
//                                                       "conforms" or the messages, one a line
import org.apache.jena.rdf.model.Model;
import org.apache.jena.riot.Lang;
import org.apache.jena.riot.RDFDataMgr;
import org.apache.jena.shacl.ShaclValidator;
import org.apache.jena.shacl.Shapes;
import org.apache.jena.shacl.ValidationReport;

import java.io.FileOutputStream;
import java.io.OutputStream;

public class JenaInterop {
    public static void main(String[] args) throws Exception {
        if (args[0].equals("rdfxml")) {
            Model model = RDFDataMgr.loadModel(args[1]);
            try (OutputStream out = new FileOutputStream(args[2])) {
                RDFDataMgr.write(out, model, Lang.RDFXML);
            }
        } else if (args[0].equals("shacl")) {
            Shapes shapes = Shapes.parse(RDFDataMgr.loadGraph(args[1]));
            ValidationReport report = ShaclValidator.get().validate(shapes, RDFDataMgr.loadGraph(args[2]));
            if (report.conforms()) {
                System.out.println("conforms");
            } else {
                report.getEntries().forEach(e -> System.out.println(e.message()));
            }
        } else {
            throw new IllegalArgumentException("rdfxml IN OUT | shacl SHAPES DATA");
        }
    }
}
